"""The names of the built-in scenarios, apart from their generators (:data:`fabgen.scenarios.scenario.BUILTIN`):
what the command line's help and choices need, without the generators' imports (Pinocchio, CasADi)."""

#: the built-in scenarios of a fixed-base arm (:mod:`fabgen.scenarios.arm`)
ARM_SCENARIOS = ("ring", "table", "dynamic", "shelf", "tracking", "circle", "arm_trap", "perceived")
#: the built-in scenarios of a robot on a mobile base (:mod:`fabgen.scenarios.mobile`)
MOBILE_SCENARIOS = ("mobile_reach", "mobile_picking", "mobile_blocked")
#: the mobile scenarios of the paper's experiment 8 (fabgen.tune.experiments)
PAPER_MOBILE_SCENARIOS = ("mobile_reach", "mobile_picking")
#: every built-in scenario, in the order of :data:`fabgen.scenarios.scenario.BUILTIN`
BUILTIN_NAMES = ARM_SCENARIOS + MOBILE_SCENARIOS
