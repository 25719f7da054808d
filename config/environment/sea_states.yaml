# Named sea states for vessel_sim's environment.sea_state, at full scale (SI units).
# Not a ROS params file: a table the simulator reads.  With environment.froude_scale
# lambda > 1 (a model-scale vessel) the simulator scales them by Froude's law: lengths
# (Hs) by 1/lambda, speeds and periods (Tp, time constants) by 1/sqrt(lambda).
#
# Chosen within the WMO sea-state codes (Hs ranges: 3 "slight" 0.5-1.25 m, 5 "rough"
# 2.5-4 m, 6 "very rough" 4-6 m; Fossen 2021, Table 10.2) with the Beaufort wind that goes
# with them (Bft 4, 6, 8: 5.5-7.9, 10.8-13.8, 17.2-20.7 m/s at 10 m), North Sea peak
# periods and gamma = 3.3 (the JONSWAP mean), and typical DP design currents.
calm:
  wind.speed: 6.0
  wind.gust_sigma: 0.6
  waves.hs: 1.0
  waves.tp: 6.5
  waves.gamma: 3.3
  current.speed: 0.2
moderate:
  wind.speed: 12.0
  wind.gust_sigma: 1.5
  waves.hs: 3.0
  waves.tp: 9.0
  waves.gamma: 3.3
  current.speed: 0.5
rough:
  wind.speed: 19.0
  wind.gust_sigma: 2.5
  waves.hs: 5.0
  waves.tp: 11.0
  waves.gamma: 3.3
  current.speed: 0.8
