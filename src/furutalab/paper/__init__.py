"""The paper's experiments (Figs. 3, 7-13), its claims checked against our numbers, and the report."""
