"""Figures like the report's (matplotlib, Agg backend), one module per subject."""
