"""The ground-truth oracle: the training labels (idvs.data.labels.make_labels) as a `Perception`."""

from __future__ import annotations

from idvs.control.perception import Perception
from idvs.data.labels import Labels


def oracle_perception(labels: Labels) -> Perception:
    """Exactly the labels the models are trained on, handed to the controller as a model output."""
    return Perception(waypoints=labels.waypoints, traffic_light=labels.traffic_light, stop_sign=labels.stop_sign,
                      junction=labels.junction, density=labels.density)
