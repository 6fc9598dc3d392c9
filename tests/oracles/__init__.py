"""Plain numpy oracles of the numba stages: slow, obviously correct, the fast kernels are tested against them."""
