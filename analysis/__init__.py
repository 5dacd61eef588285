"""Statistics, stability margins, tables, figures and the report of a result store."""
