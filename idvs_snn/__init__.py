"""SNN event backbone, timestamp discretizer and Asynchronous Fusion Transformer (arrives with a later issue)."""
