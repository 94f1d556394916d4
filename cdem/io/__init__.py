"""Files written and read by cdem: samples, run time series (H5MD) and their XDMF sidecars."""
