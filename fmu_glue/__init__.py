"""FMI glue shared by every slave: variable tables, honest model descriptions, complete FMU state.

Bundled into each FMU beside ``fmu_src``; it is the only place that imports pythonfmu.
"""
