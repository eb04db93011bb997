r"""Design optimisation of the wing's stiffness and mass distribution by gradient descent.

The question behind the source documents, "how stiff should the wing be, and where?"
(`002_...txt`: stiffness falling towards the tip; `003_...txt`: tune rod and plate to resonate
near the drive frequency; `000_...txt`: keep the first mode away from the 3rd harmonic), posed
as a constrained optimisation over a few spanwise design variables and solved with optax.

**Pieces.**

- A *parametrisation* (`Spanwise`) maps design variables to the `Wing`: the plate thickness,
  or a layer's thickness or width, at control stations (fractions of the span), linear in
  between (as every per-station value of `Wing`); two stations (0 and 1) make a linear taper,
  one value (`stations=None`) a uniform scale. Each variable lives in [lower, upper] through
  $v = l + (u - l)\,\sigma(\xi)$ of an unconstrained $\xi$ (the optimiser works on $\xi$).
  The mass follows from geometry and density (a wing given by its `mass` is converted to the
  equivalent density once), so stiffer costs mass.
- A `DesignProblem` rebuilds the modes (beam or plate finite elements, `[modes] source =
  "beam"` or `"plate"`) and the `FlappingWing` at each design, for one or several
  *operating points* (flapping frequency and amplitude); the periodic responses come from
  `steady_state` (its Newton fixed point is differentiated through the final linearised
  pass, exact at convergence).
- *Outputs* (`OUTPUTS`) are pure functions of an `Evaluation` (wing, modes, models and their
  steady states): mass, natural frequency, frequency ratio, strain harmonic, peak strain, tip
  deflection, mean force, power, lift per power, peak root torque, feathering amplitude and
  lead at a station, Floquet multiplier. Each returns one value per operating point.
- An `Objective` (an output to minimise or maximise, averaged over the operating points: a
  robust objective) and `Constraint`s (an output between bounds at every operating point).
- `optimize` minimises the augmented Lagrangian (Powell-Hestenes-Rockafellar)
  $L = J/|J_0| + \sum_i [\max(0, \lambda_i + \mu g_i)^2 - \lambda_i^2]/(2\mu)$ with
  normalised constraint violations $g_i$ (e.g. $(f_{min} - f)/f_{min}$) over the variables
  scaled to their box: by L-BFGS-B (default up to 20 variables) or Adam (above, or on
  request), updating the multipliers $\lambda_i \leftarrow \max(0, \lambda_i + \mu g_i)$
  between inner solves. It stops when the KKT residual (projected gradient of the
  Lagrangian, complementarity, feasibility, multiplier signs) is under `tol`; only then is the
  result `converged`. `starts = N` adds Latin-hypercube starts and reports every local
  optimum (`flapjax.design.optimizer`).
- `design_config` writes the optimised design back as a plain config.

**Units.** SI inside (m, kg, N, W); natural frequencies in Hz and angles in degrees at the edges
(outputs named `*_hz`, `*_deg`), strain in microstrain.
"""

from .file import DESIGN_KEYS, design_config, load_design
from .objectives import OUTPUTS, Constraint, Objective
from .optimizer import AUTO_LBFGSB_MAX_SIZE, DesignResult, optimize
from .parametrisation import ModelLeaf, Spanwise
from .problem import DesignProblem, Evaluation

__all__ = [
    "AUTO_LBFGSB_MAX_SIZE",
    "DESIGN_KEYS",
    "OUTPUTS",
    "Constraint",
    "DesignProblem",
    "DesignResult",
    "Evaluation",
    "ModelLeaf",
    "Objective",
    "Spanwise",
    "design_config",
    "load_design",
    "optimize",
]
