# The town_long routes (same recipe, same seeds, same keypoints) under night and low-sun glare; every
# route also passes a tunnel (dark interior, bright exit), so night / glare / tunnel all occur.
suite: adverse
base_suite: town_long
lighting_override: [night, glare]
