"""The studies: campaigns of closed-loop runs, their reports, tables, claims and figures."""
