"""The 4-DOF yacht model: parameters, one CasADi definition, coefficient tables, polar."""
