"""Post-processing: stress-strain fits, the lateral band, breakage and orientation statistics."""
