"""The numerical methods: collocation BVP, multiple shooting with least norm and spare unknowns,
continuation, homotopy, the optimiser."""
