"""Scripts that regenerate the paper's tables (arrive with later issues)."""
