"""Intelligence layer: everything that chooses actions (devices, the conductor, the score)."""
