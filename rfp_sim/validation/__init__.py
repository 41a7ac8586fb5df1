"""Margins checked against physics: where the closed loop really starts to saturate.

Application layer (it runs controllers in the simulator): :mod:`.onset` finds by bisection the
smallest push along a direction that saturates the tracked plan at a given instant and puts it
beside the ``exact`` and ``pinv`` directional margins there.
"""
