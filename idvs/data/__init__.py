"""Data: labels from ground truth, the object density map layout, (later) collection, shards and the Dataset."""
