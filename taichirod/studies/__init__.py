"""Studies: one module per question, each writing its data (CSV) and a matplotlib plot."""
