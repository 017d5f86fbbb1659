"""Statistics of experiment tables: T90 summaries and tests, survival, power, corrections."""
