"""When does a push saturate a tracked plan? Predicted, with its validity, and measured.

For a push f(t) = s û p(t) of known unit direction û (world frame) and unit-peak profile p
(:class:`RampPush`, :class:`ImpulsePush`) peaking at t*, and unknown peak s [N]:

.. code-block:: python

    from rfp_sim.prediction import ImpulsePush, OnsetPredictor, predict_onset, saturation_onset

    p = predict_onset(robot, traj, controller, u, 0.5, push=ImpulsePush(), method="linear")
    p.onset_n, p.t_s, p.joint        # predicted onset [N], instant [s], joint (from 1)
    p.validity.reliable, p.validity.reason, p.validity.flags, p.validity.deflection_rad
    predictor = OnsetPredictor(robot, traj, controller, 0.5, push=ImpulsePush())
    predictor.predict(u2, "static")  # further directions and methods reuse the reference
    m = saturation_onset(robot, traj, controller, u, 0.5, push=ImpulsePush())  # MuJoCo
    m.onset_n, m.saturation_t_s, m.joint, p.relative_error(m.onset_n)

- :mod:`.predict` — :func:`predict_onset` / :class:`OnsetPredictor`, methods ``static`` (the
  exact residual set at the reference over the whole run), ``pinv`` (the paper's zonotope)
  and ``linear`` (the loop's linearised response);
- :mod:`.validity` — the checks that flag a prediction, each by a stated rule (range limits,
  deflection at onset, the torque at the deflected state of :mod:`.deflected`, the zonotope's
  excess over the exact set; :data:`CLAIMED_RTOL`), a plan's :func:`range_headroom`;
- :mod:`.onset` — the measured onset, bisected in MuJoCo (:func:`saturation_onset`);
- :mod:`.response` (unit responses), :mod:`.feedback` (the controllers the linear model
  covers), :mod:`.grid` (the reference at the run's control steps), :mod:`.window` (the run),
  :mod:`.pushes` (profiles), :mod:`.instants` (a plan's one-sided instants, worst direction),
  :mod:`.first_exit` (the onset of a command affine in the push).
"""

from rfp_sim.prediction.instants import Instant as Instant
from rfp_sim.prediction.instants import plan_instants as plan_instants
from rfp_sim.prediction.instants import reference_at as reference_at
from rfp_sim.prediction.instants import worst_direction as worst_direction
from rfp_sim.prediction.onset import ONSET_RTOL as ONSET_RTOL
from rfp_sim.prediction.onset import MeasuredOnset as MeasuredOnset
from rfp_sim.prediction.onset import saturation_onset as saturation_onset
from rfp_sim.prediction.predict import METHODS as METHODS
from rfp_sim.prediction.predict import OnsetPrediction as OnsetPrediction
from rfp_sim.prediction.predict import OnsetPredictor as OnsetPredictor
from rfp_sim.prediction.predict import predict_onset as predict_onset
from rfp_sim.prediction.pushes import ImpulsePush as ImpulsePush
from rfp_sim.prediction.pushes import PushProfile as PushProfile
from rfp_sim.prediction.pushes import RampPush as RampPush
from rfp_sim.prediction.validity import CLAIMED_RTOL as CLAIMED_RTOL
from rfp_sim.prediction.validity import FLAGS as FLAGS
from rfp_sim.prediction.validity import MAX_DEFLECTION_RAD as MAX_DEFLECTION_RAD
from rfp_sim.prediction.validity import RangeHeadroom as RangeHeadroom
from rfp_sim.prediction.validity import Validity as Validity
from rfp_sim.prediction.validity import range_headroom as range_headroom
