"""What a run's signals say: errors, settling, RMS tables, contact measures."""
