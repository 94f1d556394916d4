"""@njit kernels only: geometry, detection, contact solve (and later bonds)."""
