"""The simulated tactile robot: a UR10-kinematics arm, a 3-finger gripper with fingertip
3-axis force sensors, a table, and objects, in MuJoCo. Units are SI throughout (metres,
newtons, seconds, radians); quaternions are MuJoCo's (w, x, y, z)."""
