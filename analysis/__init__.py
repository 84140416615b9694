"""Tables, figures, claims and comparisons from the runner's tidy results."""
