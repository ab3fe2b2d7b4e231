"""The MuJoCo aerial-manipulator simulator: model, rotors, arm, sensors, run loop."""
