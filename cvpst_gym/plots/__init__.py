"""Figures: engine map, and (later) the thesis's time histories. matplotlib is imported lazily."""
