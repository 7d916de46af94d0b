# The paper's simulation (section IV, Table I): 10 UAVs, 20 m x 20 m sea, one 100 bbl spill that
# starts bottom-left and drifts north / north-west. One file configures every node of the run.
# Table I as printed: rho_oil 0.85 and rho_w 1.03 g/cm^3, V0 100 bbl, U_wind 6.43 m/min toward
# north-west, U_current 0.38 m/min toward north, N 10, spray angle 30 deg, h 1 m, eps 0.1.
# Gains of section IV: beta 2, xi 1, theta 5, M 5; disturbance alpha 0.5, omega 2.
/**:
  ros__parameters:
    agents: 10
    control_rate: 50.0        # [Hz]; T = 20 ms = eps / M, the largest period without overshoot
    radio_rate: 10.0          # [Hz] beacons on /swarm/states
    density_period: 1.0       # [s] field updates; the slick moves ~1 cm per period
    workspace: [0.0, 0.0, 20.0, 0.0, 20.0, 20.0, 0.0, 20.0]   # [m]
    spray_height: 1.0         # h [m]
    spray_angle: 30.0         # full cone [deg]; spray radius h tan(15 deg) = 0.268 m
    spray_flow_rate: 1.0e-4   # [m^3/s] per spraying UAV (6 L/min)
    # The paper's vehicle: eq. 19's point mass, unbounded and ideal actuators, no body.
    dynamics: double_integrator
    accel_limit: 0.0          # [m/s^2], 0 = unbounded (the paper)
    actuator_tau: 0.0         # [s], 0 = ideal
    body_radius: 0.0          # [m], 0 = points (no buffered cells)
    # Issue 15: dispersant removes the oil it lands on (false: the paper's own figures, where
    # the oil stays and the dispersant is only booked).
    removal: true

spill_model:
  ros__parameters:
    preset: seed              # eq. 2 as printed (t in minutes, V in bbl, U in m/min)
    source_x: [6.0]           # [m] at mission start
    source_y: [5.0]           # [m]
    source_volumes: [15.8987294928]   # 100 bbl [m^3]
    rho_oil: 850.0            # [kg/m^3]
    rho_water: 1030.0         # [kg/m^3]
    current: [0.0, 0.0063333333333333]          # 0.38 m/min toward north [m/s]
    wind: [-0.0757776032385, 0.0757776032385]   # 6.43 m/min toward north-west [m/s]
    spill_age_at_start: 60.0  # [s]; Q = 4.41 m, R = 4.77 m at mission start
    grid_origin: [0.0, 0.0]   # [m]
    grid_width: 200           # [cells]
    grid_height: 200          # [cells]
    grid_resolution: 0.1      # [m/cell]
    sigma_floor: 0.01         # [m]

sim_world:
  ros__parameters:
    mode: lockstep
    seed: 1
    initial_box: [8.0, 8.0, 18.0, 18.0]   # agents start at random near the spill [m]
    disturbance_alpha: 0.5    # [m/s^2]
    disturbance_omega: 2.0    # [rad/s]
    disturbance_random_phase: false
    substeps: 4
    max_speed: 0.0            # [m/s], 0 = none
    duration: 312.0           # [s], the paper's Fig. 3 (d)
    metrics_rate: 10.0        # [Hz]
    start_timeout: 120.0      # [s wall]
    step_timeout: 10.0        # [s wall]
    oil_threshold: 1.0e-6     # [m] thicker than this counts as oil (1 um)
    dor: 20.0                 # dispersant-to-oil ratio 1:20
    dispersant_effectiveness: 0.5   # share of the DOR achieved (config.py cites the source)
    aircraft_swath_width: 1.0   # [m] baseline aircraft swath
    dose_period: 10.0         # [s] /world/dose maps

/**/uav_agent:
  ros__parameters:
    controller: smc
    beta: 2.0
    m_gain: 5.0
    eps: 0.1
    delta: 0.0001
    lambda_margin: 1.0
    accel_max: 0.0
    xi: 1.0
    theta: 5.0
    tolerance: 0.1            # [m]
    hold_time: 2.0            # [s]
    spray_deadline: 120.0     # [s] spray even if some live agent has not converged
    nozzle_threshold: 5.0e-6  # [m] spray metallic sheen and thicker only (Bonn Agreement code)
    lloyd_kp: 1.0
    lloyd_kd: 2.0
