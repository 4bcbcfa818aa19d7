"""Closed-loop evaluation by the CARLA Leaderboard 1.0 rules, and the data-collection driver
(``collect_runner``) that shares its route monitor and process pool (``pool``)."""
