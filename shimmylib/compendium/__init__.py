"""The book's machinery: recorded claims, the reproduction page, sweeps, notebook runner, plotting."""
