"""Patient-specific re-simulation and calibration of analysed recordings (METHOD.md section 6)."""
