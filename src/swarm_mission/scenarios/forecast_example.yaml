# A forecast file as the spill: a CF-NetCDF grid time series (source netcdf_grid) in a sea with
# negative coordinates, 60 m x 40 m, 6 UAVs at given starting positions. The file is generated,
# not stored: `bash scripts/example_forecast.sh` writes runs/example_forecast.nc (a Gaussian
# slick of 50 L drifting 2 cm/s east and 1 cm/s north, a frame every 60 s for 600 s), then
#   bash scripts/mission.sh --scenario forecast_example
# Physical values as in paper_table1 (Table I) where they apply.
/**:
  ros__parameters:
    agents: 6
    control_rate: 50.0        # [Hz] as Table I's scenario
    radio_rate: 10.0          # [Hz]
    density_period: 1.0       # [s] the file's frames are interpolated at these boundaries
    workspace: [-40.0, -20.0, 20.0, -20.0, 20.0, 20.0, -40.0, 20.0]   # [m]; the file's extent
    spray_height: 1.0         # h [m], Table I
    spray_angle: 30.0         # [deg], Table I
    spray_flow_rate: 1.0e-4   # [m^3/s] as paper_table1

spill_model:
  ros__parameters:
    source: netcdf_grid
    input_file: runs/example_forecast.nc   # relative: the scenario folder, then SPILL_ROOT
    input_variable: oil_thickness          # [m] (its units attribute)
    input_start: 0.0          # [s] sim time 0 = the file's first time
    outside_span: refuse
    grid_from_input: true     # publish on the file's own 1 m grid
    rho_oil: 850.0            # [kg/m^3], Table I
    rho_water: 1030.0         # [kg/m^3], Table I

sim_world:
  ros__parameters:
    mode: lockstep
    seed: 1
    initial_layout: positions
    initial_positions: [-35.0, -15.0, -35.0, 15.0, 0.0, -15.0, 0.0, 15.0, 15.0, 0.0, -10.0, 0.0]
    disturbance_alpha: 0.5    # [m/s^2], section IV
    disturbance_omega: 2.0    # [rad/s], section IV
    duration: 600.0           # [s] the file's span
    oil_threshold: 1.0e-6     # [m]
    dor: 20.0

/**/uav_agent:
  ros__parameters:
    controller: smc
    tolerance: 0.1            # [m]
    spray_deadline: 120.0     # [s]
