"""The numba engine: the CPU's time step sequence (core) and its compiled pair loop (step); the physics it
compiles is in the modules of sphstudy.solver, shared with the CUDA engine."""
