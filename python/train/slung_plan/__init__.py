"""Time-optimal planning for slung's full model: n quadrotors carrying one payload on rigid links.

Modules: `model` (the equations of crates/dynamics in CasADi, a second implementation,
compared with the Rust one through `slung.Dynamics` in python/tests/test_plan_model.py),
`ocp` (the minimum-time first or flying lap through a race task's gates: multiple shooting,
IPOPT), `pointmass` (the point mass on the same solver),
`warm_start` (initial guesses from a point-mass lap), `report`
(tensions, accelerations, a replay through the Rust model, the JSON nodes) and `cli`
(`python -m slung_plan TASK`).
"""

from slung_plan.model import SystemParams, evaluate, model_function, motor_model_function, params_of

__all__ = ["SystemParams", "evaluate", "model_function", "motor_model_function", "params_of"]
