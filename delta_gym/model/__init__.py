"""The paper's analytic model: parameters, kinematics, statics and the gravity compensator,
workspace, intended motions (trajectories) and the paper's torque tables. Pure numpy."""
