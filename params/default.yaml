# knee_sim: every parameter with its default value and unit (ROS 2 params file).
# Use: knee_sim <command> --params-file params/default.yaml [-p NAME:=VALUE ...]
#      ros2 run ... --ros-args --params-file params/default.yaml
knee_sim:
  ros__parameters:
    use_sim_time: false           # follow /clock (rosgraph_msgs/msg/Clock) instead of the wall clock
    publish_rate: 200.0           # Hz, femur pose / twist / tf
    pressure_rate: 50.0           # Hz, contact pressure, contact state, friction wrench
    input_timeout: 0.5            # s, input age after which the node reports WARN and holds the last input
    localhost_only: true          # restrict DDS to the loopback interface
    overrun_policy: fall_behind   # fall_behind | coarsen: what the node does when physics cannot keep up
    body:
      mass: 7.5                   # kg, femur mass M (paper §5.1)
      inertia: [0.4516, 0.0213, 0.4516]  # kg·m², principal moments about femur x, y, z
      side: right                 # right | left; frame is right-handed (X anterior, Y superior): +Z lateral for a right knee
    friction:
      model: B2                   # A1 A2 A3 B1 B2 B3 C1 (paper Table 1), none, or a law by name
      mu_c: 0.065                 # -, kinetic (Coulomb) coefficient
      mu_s: 0.1                   # -, static (peak) coefficient
      v0: 0.005                   # m/s, velocity scale of the ramp / Stribeck laws
      xi: 10.0                    # s/m, Bengisu–Akay (Stribeck) decay rate
      coefficient_law: model      # model | constant | wang | saikko | montes_seguedo: overrides the model's coefficient law
      chi: 1.5384615384615385     # -, mu_s/mu_c for the pressure-dependent laws (B2, B3), >= 1 (0.1/0.065)
      k_v: 100000.0               # Pa·s/m, viscous traction coefficient (viscous laws, eq. 5–7)
      delta_v: 1.0                # -, exponent of nonlinear viscous friction (eq. 6)
      v_q: 0.005                  # m/s, Stribeck velocity of eq. 9 and of LuGre's steady state
      delta_q: 2.0                # -, Stribeck exponent of eq. 9
      v_d: 0.0001                 # m/s, Karnopp dead band (eq. 11)
      c1:
        srr_min: 0.1              # -, floor of the sliding-to-rolling ratio in Montes-Seguedo's law (C1)
        v_m_min: 0.001            # m/s, floor of the entrainment speed in C1
        sigma_max_min: 1000000.0  # Pa, floor of the condyle's maximum pressure in C1
        mu_max: 0.25              # -, cap of mu in C1
      lugre:
        sigma0: 10000.0           # 1/m, bristle stiffness per unit pressure
        sigma1: 0.1               # s/m, bristle damping per unit pressure
        sigma2: 0.0               # Pa·s/m, viscous traction coefficient
      dahl:
        sigma0: 10000.0           # 1/m, rest stiffness per unit pressure
    contact:
      mesh_size: 0.0004           # m, projected spacing of the tibial node grid on XZ
      relaxation_time: 0.0001     # s, Kelvin–Voigt relaxation time tau
      youngs_modulus: 463000000.0 # Pa, polyethylene E
      poisson_ratio: 0.46         # -, polyethylene nu
    geometry:
      femur_stl: ""               # path, femoral component STL; empty = built-in implant
      insert_stl: ""              # path, tibial insert STL; empty = built-in implant
    ligaments:
      enabled: true               # include ligament forces
      epsilon1: 0.03              # -, toe-region strain eps1 of the Blankevoort law (toe ends at 2·eps1)
      bundles: [MCLd, MCLs, LCL, PCLal, PCLpm]  # bundle names of the strand table (pCAP also available)
      stiffness_scale: 1.0        # -, factor on every strand stiffness
      strands_file: ""            # path, strand table CSV (columns as src/data/ligaments_gc6_dm.csv); empty = built-in
      wrapping: true              # wrap collateral ligaments over cylinders at the insert rims
      wrap_radius: 0.005          # m, radius of the rim wrapping cylinders
      wrap_half_width: 0.0397     # m, medial-lateral half-width where the rim cylinders touch the insert
      wrap_height: 0.008          # m, height of the rim cylinder axes above the insert base
    integrator:
      tolerance: 0.000005         # -, RKF45 error tolerance on the scaled local error
      min_step: 0.00005           # s, minimum step (accepted and counted below it)
      max_step: 0.001             # s, maximum step
    gait:
      body_weight: 75.0           # kg, subject body weight of the built-in profile
      cycle_duration: 1.1         # s, one gait cycle of the built-in profile
      cyclic: true                # gait files are one repeating cycle (wrap); false: hold end values, flagged
      smoothing_cutoff: 12.0      # Hz, half-gain cut-off of the smoothing of flexion samples from files (0 = off)
    wear:
      enabled: true               # accumulate wear during the run
      archard_factor: 2.2e-16     # m³/(N·m), Archard wear factor of method i
      cs_floor: 0.001             # -, floor of the cross-shear ratio in methods ii and iii
      cycles: 5000000.0           # -, cycles in service for extrapolated wear and creep
      update_every: 0             # cycles between insert-surface updates with wear (0 = never)
    record:
      chunk_duration: 1.0         # s, longest log-time span of one MCAP chunk (what a crash can lose at most)
      chunk_size: 1048576         # bytes, uncompressed size at which a chunk closes early
      compression: zstd           # zstd | none
      queue_capacity: 4096        # messages queued to the writer thread; a full queue drops and counts
