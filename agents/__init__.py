"""Learning agents for goal ordering and table angles (to come: issue 5).

MaskablePPO (sb3-contrib) on the :mod:`envs` environments and an attention / pointer policy in
torch; training and evaluation commands; small shipped checkpoints.
"""

__all__: list[str] = []
