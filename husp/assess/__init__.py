"""Assessment: the metrics of an attempt, its storage, the standards (docs/assessment.md)."""
