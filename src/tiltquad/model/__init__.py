"""The robot and its physics: description, rigid-body dynamics (Pinocchio and the compiled chain), contact, kinematics and IK, references, sensors and the robot's export."""
