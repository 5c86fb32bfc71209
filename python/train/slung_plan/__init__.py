"""Time-optimal planning for slung's full model: n quadrotors carrying one payload on rigid links.

`model` writes the equations of crates/dynamics in CasADi (a second implementation, compared
with the Rust one through `slung.Dynamics` in python/tests/test_plan_model.py); `ocp` builds and
solves a minimum-time lap through a race task's gates with IPOPT.
"""

from slung_plan.model import SystemParams, evaluate, model_function, motor_model_function, params_of

__all__ = ["SystemParams", "evaluate", "model_function", "motor_model_function", "params_of"]
