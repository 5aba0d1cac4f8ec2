"""Control: discrete PID inner loop, trunk-capture planner, mission supervisor."""
