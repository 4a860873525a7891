"""Plots (and, later, live views and videos). Needs the viz extra: pip install 'sim2real[viz]'."""
