# One elliptical slick of the spill model (one source).

# slick centre [m, map]
geometry_msgs/Point center
# direction of the major axis = drift direction [rad, ENU, from +x counter-clockwise]
float64 heading
# full major axis length R of eq. 2 [m]
float64 major_axis
# full minor axis length Q of eq. 2 [m]
float64 minor_axis
# standard deviation of the thickness along the major axis [m]
float64 sigma_major
# standard deviation of the thickness along the minor axis [m]
float64 sigma_minor
# oil volume of this slick [m^3]
float64 volume
# slick area A of eq. 1 [m^2]
float64 area
# advective drift velocity U_a of eq. 3 [m/s, map]
geometry_msgs/Vector3 drift
