# Damage of the tibial insert estimated by one wear method, at the cycle count of
# the enclosing WearState. SI units.

# Largest linear wear depth on the medial condyle [m].
float64 max_linear_wear_medial

# Largest linear wear depth on the lateral condyle [m].
float64 max_linear_wear_lateral

# Volumetric wear of the whole insert [m^3].
float64 volumetric_wear

# Largest creep (cold-flow) depth [m]. Creep does not depend on the wear method; it is
# repeated here so that each estimate carries its damage depth (wear + creep).
float64 max_creep
