"""The paper's application on the master library: its system (the arm and one law per FMU), the
Table 3 report and running figures, the figures 4-13, the robustness study."""

FIGURE_FORMATS = ("png", "pdf", "svg")  # of the figures 4-13 (here: the command line's parser reads it without NumPy)
