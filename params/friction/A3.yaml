# Friction case A3 of Table 1, Askari & Andersen, "On the effect of friction on
# tibiofemoral joint kinematics", Appl. Sci. 2021 (the paper's default values).
# Modified Coulomb with Saikko's μ_c(σ) = 0.32·(σ/1.1)^-0.68 (σ ≥ 1.1 MPa), 0.32 − 0.0579·(σ−1.1)² below.
# Use with any command: knee_sim friction --params-file params/friction/A3.yaml --plot A3.png
# Units SI: speeds in m/s, ξ in s/m, pressures in Pa (the empirical laws convert to MPa).
knee_sim:
  ros__parameters:
    friction:
      model: A3
      v0: 0.005       # end of the ramp [m/s] (5 mm/s)
