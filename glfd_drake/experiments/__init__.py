"""The paper's experiments (validation, user study) and placement suggestions, as library code."""
