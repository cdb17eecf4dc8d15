# NumPy/SciPy, the ground truth.
name: reference
