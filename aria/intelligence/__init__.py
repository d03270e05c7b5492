"""Intelligence layer: everything that chooses actions (devices, conductor, IFP, score, console)."""
