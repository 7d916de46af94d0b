# The 2021 Huntington Beach spill (pipeline P00547, San Pedro Bay, California) as OpenDrift's
# OpenOil runs it, treated by 10 spraying UAVs. Documented (NOAA IncidentNews, incident 10361,
# "Pipeline Spill Huntington Beach, CA", 2021-10-02): 588 bbl (93.5 m^3) of crude oil released
# at about 33 deg 38.28' N, 118 deg 5.20' W, a sheen first reported at 18:13 local time on
# 1 October 2021 (01:13 UTC on 2 October). The pipeline carried the crude of Platform Elly
# (NTSB), an oil in OpenOil's ADIOS library. Assumed, as no record gives them: the release all
# at once at the first report, the response 30 min later, a 6 m/s afternoon sea breeze toward
# east-south-east and a 0.1 m/s current toward south-east (constants; give forcing_files for
# a real hindcast). The GSHHG coastline is on (the beach is 6-8 km north-east).
# The map frame is ENU about the release point; the UAVs, the ship and the aircraft as in
# lehr1984_realistic.
#   bash scripts/mission.sh --scenario openoil_huntington
/**:
  ros__parameters:
    agents: 10
    control_rate: 10.0        # [Hz]; eps / M = 0.1 s
    radio_rate: 2.0           # [Hz]
    density_period: 5.0       # [s]
    workspace: [-500.0, -1200.0, 1500.0, -1200.0, 1500.0, 800.0, -500.0, 800.0]   # [m]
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


spill_model:
  ros__parameters:
    source: openoil
    reference_from_input: false
    reference_lat: 33.638             # [deg] 33 deg 38.28' N (NOAA IncidentNews 10361)
    reference_lon: -118.08667         # [deg] 118 deg 5.20' W
    oil_type: Platform Elly           # ADIOS: the crude P00547 carried
    release_x: 0.0                    # [m] at the reference
    release_y: 0.0
    release_radius: 100.0             # [m] (assumed)
    release_volume: 93.48             # [m^3] 588 bbl
    release_duration: 0.0
    release_time: '2021-10-02T01:13:00'
    spill_age_at_start: 1800.0        # [s] the response arrives 30 min after
    elements: 2000
    model_time_step: 60.0             # [s]
    model_duration: 21600.0           # [s] 6 h of model time at most
    wind: [5.543, -2.296]             # [m/s] 6 m/s toward ESE (assumed)
    current: [0.0707, -0.0707]        # [m/s] 0.1 m/s toward SE (assumed)
    wave_height: -1.0                 # from the wind
    water_temperature: 19.0           # [degC] (assumed, October off Orange County)
    salinity: 33.5                    # [psu] (assumed)
    landmask: true
    openoil_seed: 1
    horizontal_diffusivity: 1.0       # [m^2/s]
    treatment: ift
    grid_origin: [-500.0, -1200.0]
    grid_width: 100
    grid_height: 100
    grid_resolution: 20.0             # [m/cell]

sim_world:
  ros__parameters:
    mode: lockstep
    seed: 3
    initial_box: [200.0, -700.0, 800.0, -100.0]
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
    refill_base: [800.0, -800.0]   # [m] the ship
    refill_time: 60.0         # [s] a crew's tank swap (assumed: no datasheet gives it)
    refill_radius: 5.0        # [m]
    transit_speed: 7.0        # [m/s]
    transit_gain: 0.5         # [1/s]
    lloyd_kp: 0.05
    lloyd_kd: 0.5

# What a study's --ensemble draws members from (docs/studies.md); not a node's section. For
# forcing files, add e.g. `forcing_files: {files: 'forcing/member_*.nc'}`: member m flies file m.
ensemble:
  # Forecast 10 m wind: RMS vector errors of 1-2 m/s at day 1 over the sea (ECMWF, "Evaluation
  # of ECMWF forecasts", Technical Memoranda, yearly); 1 m/s per component.
  wind: {normal: [1.0, 1.0]}
  # Surface current: RMS errors of 0.05-0.1 m/s against drifters (Metzger et al. 2017,
  # "Validation test report for GOFS 3.1", NRL/MR/7320).
  current: {normal: [0.05, 0.05]}
  # The pipeline's break, located to about 100 m before divers found it (assumed).
  release_x: {normal: 100.0}
  release_y: {normal: 100.0}
  # 588 bbl was the final estimate; early ones ranged from 126,000 gallons (3000 bbl) down
  # (USCG Unified Command, October 2021): log-normal, sd 0.5.
  release_volume: {lognormal: 0.5, min: 1.0}
