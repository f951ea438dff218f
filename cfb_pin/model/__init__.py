"""The analytic branch model in design units (mm, g, N, rad): design, target, geometry, torque, objective, evaluator."""
