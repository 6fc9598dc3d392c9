"""Plain numpy oracles of the numba stages: slow, obviously correct; the kernels are tested against them."""
