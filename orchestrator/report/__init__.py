"""What is computed and drawn from a result: key figures, settling, validity, the paper's
conclusions, figures and what a run leaves in its folder.
"""
