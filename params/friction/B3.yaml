# Friction case B3 of Table 1, Askari & Andersen, "On the effect of friction on
# tibiofemoral joint kinematics", Appl. Sci. 2021 (the paper's default values).
# Stribeck (Bengisu–Akay) with Saikko's μ_c(σ) and μ_s = χ·μ_c.
# Use with any command: knee_sim friction --params-file params/friction/B3.yaml --plot B3.png
# Units SI: speeds in m/s, ξ in s/m, pressures in Pa (the empirical laws convert to MPa).
knee_sim:
  ros__parameters:
    friction:
      model: B3
      chi: 1.5384615384615385   # μ_s/μ_c = 0.1/0.065 [-]
      v0: 0.005       # speed of the peak [m/s] (5 mm/s)
      xi: 10.0        # decay [s/m]
