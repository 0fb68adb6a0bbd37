# Friction case A2 of Table 1, Askari & Andersen, "On the effect of friction on
# tibiofemoral joint kinematics", Appl. Sci. 2021 (the paper's default values).
# Modified Coulomb with Wang's μ_c(σ) = 0.18·σ^-0.33 (σ ≥ 0.37 MPa), 0.25 below.
# Use with any command: knee_sim friction --params-file params/friction/A2.yaml --plot A2.png
# Units SI: speeds in m/s, ξ in s/m, pressures in Pa (the empirical laws convert to MPa).
knee_sim:
  ros__parameters:
    friction:
      model: A2
      v0: 0.005       # end of the ramp [m/s] (5 mm/s)
