"""Sensors: RGB camera model, LiDAR, DVS event simulator, event frames (sim -> sensors -> data)."""
