# Friction case B1 of Table 1, Askari & Andersen, "On the effect of friction on
# tibiofemoral joint kinematics", Appl. Sci. 2021 (the paper's default values).
# Stribeck (Bengisu–Akay): μ = μ_s·(1 − (|u_t|−v0)²/v0²) below v0, μ_c + (μ_s−μ_c)·exp(−ξ(|u_t|−v0)) above.
# Use with any command: knee_sim friction --params-file params/friction/B1.yaml --plot B1.png
# Units SI: speeds in m/s, ξ in s/m, pressures in Pa (the empirical laws convert to MPa).
# (§8.1 / Figure 5 of the paper use μ_s = 0.1, μ_c = 0.085, v0 = 0.001 instead.)
knee_sim:
  ros__parameters:
    friction:
      model: B1
      mu_c: 0.065     # kinetic coefficient [-]
      mu_s: 0.1       # static (peak) coefficient [-]
      v0: 0.005       # speed of the peak [m/s] (5 mm/s)
      xi: 10.0        # decay [s/m]
