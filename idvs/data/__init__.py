"""Data: labels from ground truth, the object density map layout, what collection saves, shards and the Dataset.

Nothing here imports ``idvs.control`` or ``idvs.eval`` (control imports the labels from here); the
collection driver, which runs the expert, is ``idvs.eval.collect_runner``.
"""
