"""The reproduction report (reports/REPRODUCTION.md): claims, checks, figures, prose."""
