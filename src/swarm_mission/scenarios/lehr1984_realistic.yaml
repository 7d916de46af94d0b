# A spill at real scale: Lehr et al. (1984) spreading in its own units (V in bbl, U in knots,
# t in minutes), a 2 km x 2 km sea, 10 UAVs flying at 30 m with a 90 deg spray cone (30 m
# radius), bounded speed and acceleration. 100 bbl, 10 min old at mission start, 5 m/s wind
# toward north-east, 0.2 m/s current toward north. The vehicle is a large spraying multirotor
# (DJI Agras T30 class) under a PX4 / ArduPilot position controller.
/**:
  ros__parameters:
    agents: 10
    control_rate: 10.0        # [Hz]; eps / M = 0.1 s
    radio_rate: 2.0           # [Hz]
    density_period: 5.0       # [s]
    workspace: [0.0, 0.0, 2000.0, 0.0, 2000.0, 2000.0, 0.0, 2000.0]   # [m]
    spray_height: 30.0        # [m]
    spray_angle: 90.0         # [deg]
    spray_flow_rate: 1.3333e-4  # [m^3/s] per spraying UAV: 8 L/min, DJI Agras T30 max spray rate
    dynamics: double_integrator
    # PX4 v1.14 mc_pos_control_params.c: MPC_ACC_HOR_MAX = 5 m/s^2.
    accel_limit: 5.0          # [m/s^2]
    # ArduPilot AC_AttitudeControl.cpp: AC_ATTITUDE_CONTROL_INPUT_TC_DEFAULT = 0.15 s for Copter,
    # the time constant with which the attitude (hence horizontal acceleration) follows its
    # set-point.
    actuator_tau: 0.15        # [s]
    # DJI Agras T30 specifications (dji.com/t30/specs): 2858 x 2685 mm with arms and propellers
    # unfolded, so a circle of radius sqrt(1.429^2 + 1.343^2) = 1.96 m holds the airframe.
    body_radius: 2.0          # [m]
    # Issue 15: dispersant removes the oil it lands on (false: the paper's own figures, where
    # the oil stays and the dispersant is only booked).
    removal: true
    # Issue 40: responders fly on a drift forecast and their own sensors, never the truth
    # (docs/sensing.md); --set knowledge=oracle flies the omniscient baseline.
    knowledge: forecast

spill_model:
  ros__parameters:
    preset: lehr1984
    source_x: [600.0]
    source_y: [500.0]
    source_volumes: [15.8987294928]   # 100 bbl [m^3]
    rho_oil: 850.0
    rho_water: 1025.0
    current: [0.0, 0.2]               # [m/s]
    wind: [3.5355339059, 3.5355339059]  # 5 m/s toward north-east [m/s]
    spill_age_at_start: 600.0         # [s]
    grid_origin: [0.0, 0.0]
    grid_width: 200
    grid_height: 200
    grid_resolution: 10.0             # [m/cell]
    sigma_floor: 1.0
    # The forecast's drift 30 % fast: the wind drift factor's own uncertainty (1-6 %, 3 % most
    # used: ASCE Task Committee, J. Hydraul. Eng. 122, 1996).
    forecast_drift_error: 0.3
    forecast_drift_angle: 0.0

sim_world:
  ros__parameters:
    mode: lockstep
    seed: 3
    initial_box: [1000.0, 200.0, 1600.0, 800.0]
    disturbance_alpha: 0.5
    disturbance_omega: 2.0
    disturbance_random_phase: true
    substeps: 4
    max_speed: 7.0                    # [m/s] DJI Agras T30: max operating flight speed 7 m/s
    duration: 900.0                   # [s]
    metrics_rate: 2.0
    start_timeout: 120.0
    step_timeout: 10.0
    oil_threshold: 1.0e-6     # [m] thicker than this counts as oil (1 um)
    dor: 20.0                 # dispersant-to-oil ratio 1:20
    dispersant_effectiveness: 0.5   # share of the DOR achieved (config.py cites the source)
    aircraft_swath_width: 50.0   # [m] baseline aircraft swath
    dose_period: 10.0         # [s] /world/dose maps

/**/uav_agent:
  ros__parameters:
    controller: smc
    beta: 0.5
    m_gain: 5.0
    eps: 0.5
    delta: 0.01
    lambda_margin: 1.0
    accel_max: 5.0                    # [m/s^2]
    xi: 1.0
    theta: 2.0
    tolerance: 5.0                    # [m]
    hold_time: 5.0
    spray_deadline: 120.0     # [s] spray even if some live agent has not converged
    nozzle_threshold: 5.0e-6  # [m] spray metallic sheen and thicker only (Bonn Agreement code)
    # DJI Agras T30 (DJI, Agras T30 specifications): operating tank 30 L; it refills at a ship
    # south-east of the slick and flies there at its max operating speed, 7 m/s (max_speed).
    tank_volume: 0.03         # [m^3]
    refill_base: [1200.0, 300.0]   # [m] the ship
    refill_time: 60.0         # [s] a crew's tank swap (assumed: no datasheet gives it)
    refill_radius: 5.0        # [m]
    transit_speed: 7.0        # [m/s]
    transit_gain: 0.5         # [1/s]
    lloyd_kp: 0.05
    lloyd_kd: 0.5

# What a study's --ensemble draws members from (docs/studies.md): the forecast's inputs as a
# responder knows them on the day. Not a node's section.
ensemble:
  # Forecast 10 m wind: RMS vector errors of 1-2 m/s at day 1 over the sea (ECMWF, "Evaluation
  # of ECMWF forecasts", Technical Memoranda, yearly); 1 m/s per component.
  wind: {normal: [1.0, 1.0]}
  # Surface current from an ocean model: RMS errors of 0.05-0.1 m/s against drifters
  # (Metzger et al. 2017, "Validation test report for GOFS 3.1", NRL/MR/7320); 0.05 per component.
  current: {normal: [0.05, 0.05]}
  # Where the release is: a reported position, assumed good to about 50 m.
  source_x: {normal: [50.0]}
  source_y: {normal: [50.0]}
  # How much was released: first estimates are often off by a factor of 2 or more (NRC 2003,
  # "Oil in the Sea III"); log-normal, sd 0.5 (x 1.65 at one sd).
  source_volumes: {lognormal: [0.5]}
  # The forecast's own drift error (ASCE Task Committee 1996: drift factor 1-6 %, 3 % typical).
  forecast_drift_error: {uniform: [0.0, 0.5]}
