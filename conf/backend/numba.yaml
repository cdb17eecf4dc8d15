# The compiled one-core kernels (numba): the CPU yardstick. Needs pip install ".[numba]".
name: numba
