"""Rerun recordings (.rrd, rerun-sdk 0.41) of closed-loop runs, one or several side by side.

Timeline ``sim_time`` [s]. Per run, under ``/<run>/`` (every step unless said otherwise):

- ``margin/margin_exact``, ``margin/margin_pinv`` — the **margin**, radius of the largest ball
  in the residual force polytope [N]: the force the arm resists from its *worst* direction;
- ``margin/directional_exact``, ``margin/directional_pinv`` — the **directional margin**, the
  largest force along the current f/|f| that stays admissible [N]
  (:func:`~rfp_sim.polytope.directional_margin`; absent where f = 0): |f| above the exact one
  means f is outside the admissible set, whatever the ball radius says;
- ``margin/f_norm`` |f| [N]; ``margin/planned_exact``, ``margin/planned_pinv`` the margins of
  the plan's nodes (points);
- ``error/joint_rad`` ‖q_ref − q‖ [rad] and ``error/ee_mm`` the EE distance [mm] (two views);
- ``torque/cmd`` τ_cmd normalised to [−1, 1] by the limits, one hue per joint, and
  ``torque/limit`` the ±1 limits as grey dots (one series); ``saturation/joints`` the saturated
  count;
- ``status`` — markdown: the run, its description, the context (scenario, push) and summary;
- ``world/`` in 3-D at ``record_hz`` (default 100 Hz): the links, the whiteboard, the EE point,
  the planned and actual EE paths (static), the force arrow at the EE and the exact admissible
  set ``world/admissible_set_exact`` (mesh with normals, and its ``edges``), both at
  ``force_scale_m_per_n`` (default 0.25 mm per N); ``world/largest_push`` the largest push,
  static, so it shows from the first frame.

Colours are fixed per series (:mod:`rfp_sim.recording.style`). The embedded blueprint puts
the runs side by side, laid out for a 1600×1000 window, with a fixed camera, legends in a band
without data and the time panel collapsed, and opens looping over the first saturation or the
largest push (:mod:`rfp_sim.recording.layout`). The file is written to a temporary name in the
target folder and renamed when complete. :mod:`rfp_sim.recording.expected` and
:mod:`rfp_sim.recording.viewer_check` check that a running viewer shows a written file
(``docs/viewer_checks.md``).
"""

from rfp_sim.recording.layout import blueprint as blueprint
from rfp_sim.recording.writer import RecordingOptions as RecordingOptions
from rfp_sim.recording.writer import RunRecord as RunRecord
from rfp_sim.recording.writer import write_recording as write_recording
