"""The SPH engine: the backend interface (backend.py) and the Numba backend (core.py and the compiled
functions of kernels, physics, cells, step, integrator, boundaries, walls, filters, forces, shifting)."""
