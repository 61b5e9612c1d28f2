"""Looking at results: validation views, plots, the Meshcat scene and the HTML report."""
