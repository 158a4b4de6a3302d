"""The BRHL robot: leg parameters, the four-bar knee, URDF generation and the nominal dynamics."""
