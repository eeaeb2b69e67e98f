# Electric braking with wheel-slide protection (issue #16, item 3): the paper's locomotive and gains
# on a lighter train, a second of traction at 8 m/s, then full electric brake to a stop, the rail
# turning from dry to wet 4 s into the brake. Units are SI unless a key says otherwise.
name: braking
base: paper                 # every other value is the paper's (paper.yaml)
duration: 18.0              # s: covers the stop (every stack is below 0.1 m/s after 15.5 s, here and on the low-adhesion patch)
initial_vehicle_speed: 8.0  # m/s (28.8 km/h)

locomotive:
  total_mass: 5.0e+5        # kg: the locomotive (240 t) and 260 t of train. The paper's 6000 t would
                            # need ~90 s of simulated time to stop on the electric brake alone; the axle
                            # dynamics WSP is about depend on it only through dv_t/dt.

electric_brake:             # HXD1 dynamic brake (Wikipedia, "China Railways HXD1", brake force:
                            # "max. 461 kN, continuous 461 to 288 kN @75 to 120 km/h", 9.6 MW maximum)
  max_force: 4.61e+5        # N for the locomotive: 57.6 kN per axle, 5.72 kN m per motor
  max_power: 9.6e+6         # W: 461 kN up to 75 km/h, then constant power (288 kN at 120 km/h)
  fade_speed: 1.389         # m/s (5 km/h): below it the force fades linearly to zero at standstill.
                            # An assumption: the source gives no low-speed figure; IGBT converters brake
                            # electrically down to a few km/h, where the friction brake takes over.

demand:                     # time -> the driver's demand: +1 full traction, -1 full electric brake (with
                            # this schedule the graph carries it on /locomotive/demand; without, d = +1)
  - {start: 0.0, demand: 1.0}
  - {start: 1.0, demand: -1.0}

schedule:                   # dry while the brake builds up, wet from 5 s: the brake force (57.6 kN per
  - {start: 0.0, surface: dry}   # axle) is below the dry adhesion limit (85 kN) and above the wet one (47 kN)
  - {start: 5.0, surface: wet}
