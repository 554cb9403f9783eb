"""Planners: the GS/SA/TS/ISA direction rules (eqs. 6–12), annealing (eqs. 7–8), the
initial survey, the geofence and the integrated move of Fig. 7 (eqs. 27–28)."""
