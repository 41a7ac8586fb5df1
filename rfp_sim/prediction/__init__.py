"""Margins checked against physics: where the closed loop really starts to saturate.

:mod:`.onset` finds by bisection the smallest push along a direction that saturates the tracked
plan at a given instant (any :class:`~rfp_sim.sim.controller.Controller` in ``simulate``) and
puts it beside the ``exact`` and ``pinv`` directional margins there; :mod:`.pushes` holds the
push profiles, :mod:`.instants` the one-sided instants of a plan and its worst direction.
"""
