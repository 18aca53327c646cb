"""Every figure, static (matplotlib) and interactive (plotly). Figures read datasets only."""
