"""empc: engagement-aware human-in-the-loop robotics (E-MPC); the task-agnostic core."""

from .compat import refuse_removed_modules

refuse_removed_modules()
