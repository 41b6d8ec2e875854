"""Drivers that execute checked plans: dry-run on the model, the iiwa, the gripper."""
