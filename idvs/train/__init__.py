"""Training (issue 12): config, route split, synchronous augmentation, the trainer (AdamW, warm-up + cosine,
DDP, exact resume, atomic safetensors checkpoints) and open-loop evaluation. See each module's docstring."""
