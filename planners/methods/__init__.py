"""Planning methods: each an options dataclass beside its solver, all behind one registry.

- :mod:`armtable.planners.methods.registry` - name -> options class and run function;
  :func:`make_options` and :func:`solve`, used by the CLI, the experiments and the agents;
- :mod:`armtable.planners.methods.paper` - the paper's pipeline and Table II methods (``gm``,
  ``dm``, ``rs_gm1``, ``rs_dm1``, ``rs_gm2``, ``rs_dm2``) with the 2-opt outer loop;
- :mod:`armtable.planners.methods.joint` - ``joint``: order and configurations together;
- :mod:`armtable.planners.methods.robotsp`, :mod:`armtable.planners.methods.gtsp`,
  :mod:`armtable.planners.methods.gtsp_lkh` - peers.
"""

from armtable.planners.methods.registry import ALL_METHODS, REGISTRY, MethodSpec, make_options, method_fields, solve

__all__ = ["ALL_METHODS", "REGISTRY", "MethodSpec", "make_options", "method_fields", "solve"]
