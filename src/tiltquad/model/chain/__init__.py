"""The aerial manipulator as its own kinematic chain, for compiled code: the robot packed into flat
parameters (:mod:`.model`), its dynamics and frames specialised to this chain's structure
(:mod:`.manipulator`: Pinocchio's deliberate twin, tested against it) and the compiled IK (:mod:`.ik`)."""
