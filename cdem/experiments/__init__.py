"""Loading programmes run on a packed sample (uniaxial compression)."""
