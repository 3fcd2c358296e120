"""The paper's Table 3, as printed: IAE and ITAE over [0, 2] s per law and joint."""

TABLE3 = {
    "APIDSM": {"joint1": {"IAE": 0.03921, "ITAE": 0.00393}, "joint2": {"IAE": 0.07269, "ITAE": 0.007806}},
    "ITSM": {"joint1": {"IAE": 0.135, "ITAE": 0.03919}, "joint2": {"IAE": 0.2306, "ITAE": 0.06861}},
    "ANFTSM": {"joint1": {"IAE": 0.1272, "ITAE": 0.04142}, "joint2": {"IAE": 0.2415, "ITAE": 0.09188}},
}
