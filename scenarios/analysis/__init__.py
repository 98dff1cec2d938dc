"""What every experiment and study shares to judge its data: statistics, verdict types,
tidy tables, figures, the claims x readings matrix and the HTML report.
"""
