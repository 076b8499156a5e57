"""The phase-plane engine of the switching methods, one concept per module.

rows
    A constraint row's coefficients, its s̈ bounds at (s, ṡ), a point evaluator.
mvc
    The maximum-velocity curve in closed form, and the s̈ on it.
table
    The per-piece Chebyshev coefficient table the compiled engine runs on.
feasibility
    The presolve: obstructions every motion meets, and the unreachable boundary speeds.
integrator
    The branch protocol (start, direction → knot curve, times, stop, events), the compiled
    integrator, the engine's options and warm-up.
oracle
    The SciPy integrator and its constant-s̈ profiles: the test oracle of the compiled engine.
switching_points
    The switching-point search on the MVC.
stops
    Stops of the path (dq/ds = 0 on every joint) and their switching points.
velocity_cap
    The joint-velocity cap and the slides along it.
assembly
    The profile built from branches and slides, thinned and self-checked.
"""
