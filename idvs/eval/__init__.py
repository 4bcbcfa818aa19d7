"""Closed-loop evaluation by the CARLA Leaderboard 1.0 rules."""
