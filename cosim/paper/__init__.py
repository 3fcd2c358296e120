"""The paper's application on the master library: its system (the arm and one law per FMU), the
Table 3 report and running figures, the figures 4-13, the robustness study."""
