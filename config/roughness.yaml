# symtrack parameter file: the paper set with measured-form short-wave roughness (see below).
# ROS 2 parameter-file layout, so the monitoring node reads the same file.
# Units are SI and part of every key name. Each value says where it comes from:
#   "stated in paper"  = given in the seed paper (Adv. Mech. Eng. 2018, doi 10.1177/1687814018804746)
#   "assumed: ..."     = our choice, with its source or reason
symtrack:
  ros__parameters:
    track:
      rail:
        youngs_modulus_pa: 2.059e11          # Pa; assumed: Zhai's standard CHN60 rail values
        second_moment_m4: 3.217e-5           # m^4; assumed: same source (CHN60)
        mass_per_length_kg_per_m: 60.64      # kg/m; assumed: same source (CHN60)
        loss_factor: 0.0                     # dimensionless; assumed: no rail damping (docs/model.md, "Track parameters")
      support_spacing_m: 0.4284              # m; assumed: calibrated so that K0 gives 124.9 Hz (see calibration)
      elements_per_span: 7                   # count; assumed: paper's "16 DOFs per substructure" = 7 Hermite elements
      pad:
        k0_n_per_m: 1.6e7                    # N/m per rail seat; stated in paper (GJ-III pad, 16 kN/mm at 3-5 Hz)
        f0_hz: 4.0                           # Hz; assumed: midpoint of the paper's 3-5 Hz
        exponent: 0.131                      # dimensionless log-log slope; stated in paper (20 degC)
        damping_model: viscous               # assumed: reproduces the paper's PSD magnitudes (docs/model.md, "Pad damping models")
        viscous_damping_n_s_per_m: 5.0e4     # N*s/m per rail seat; assumed: typical Zhai-type value
        loss_factor: 0.0                     # dimensionless; not used by the viscous model
        valid_max_hz: 1000.0                 # Hz; stated in paper (pad measured up to 1000 Hz)
      generator:
        enabled: false                       # switch the rail-borne generator on (or use --generator on)
        added_mass_kg_per_m: 15.0            # kg/m; stated in paper
        added_second_moment_m4: 1.454e-6     # m^4 (145.4 cm^4); stated in paper
      calibration:
        target: "paper Table 2 constant-stiffness rail natural frequency"
        target_value_hz: 124.9               # Hz; stated in paper
        method: spacing                      # spacing | pad_stiffness | none
        derived_spacing_m: 0.4284            # m; derived: K0 / ((2 pi f)^2 m), checked on load to 0.1 %
        note: "m*l = 25.98 kg per rail seat implied by K0 = 16 kN/mm; physical metro spacing would be 0.6 m"
    vehicle:
      convention: full_vehicle               # masses of the whole car; the code halves them per rail
      car_body_mass_kg: 38000.0              # kg; assumed: published Chinese metro B-car data (AW2 load)
      car_body_pitch_inertia_kg_m2: 1.4e6    # kg*m^2; assumed: same data
      bogie_mass_kg: 3000.0                  # kg; assumed: same data
      bogie_pitch_inertia_kg_m2: 2.0e3       # kg*m^2; assumed: same data / Zhai-type sets
      wheelset_mass_kg: 1500.0               # kg; assumed: same data
      primary_stiffness_n_per_m: 1.5e6       # N/m per axle box; assumed: same data (1.7 MN/m quoted)
      primary_damping_n_s_per_m: 1.5e4       # N*s/m per axle box; assumed: typical metro bogie
      secondary_stiffness_n_per_m: 3.5e5     # N/m per air spring; assumed: typical metro air spring
      secondary_damping_n_s_per_m: 3.0e4     # N*s/m per side; assumed: typical metro damper
      half_bogie_distance_m: 6.3             # m; assumed: B-type car, 12.6 m between bogie centres
      half_wheelbase_m: 1.1                  # m; assumed: B-type bogie, 2.2 m wheelbase
      speed_mps: 22.2222                     # m/s (80 km/h); assumed: metro service speed
    contact:
      stiffness: hertz                       # linearise Zhai's Hertz law (or "given" + stiffness_n_per_m)
      wheel_radius_m: 0.42                   # m; assumed: 840 mm new B-type wheel
      tread: conical                         # assumed: new conical tread
      static_wheel_load_n: 70000.0           # N; assumed: 14 t axle-load design limit (masses give 61.3 kN)
    irregularity:
      spectrum: aar                          # stated in paper (American spectrum)
      grade: 5                               # stated in paper
      extrapolate: formula                   # beyond the roughness table's shortest band (3.15 mm): continued
      roughness:                             # docs/model.md, "Short-wave roughness"
        rail: iso3095_limit                  # assumed: ISO 3095:2013 limit (a smooth rail); use rail: table with a measured EN 15610 spectrum
        wheel: disc_braked                   # assumed: CNOSSOS-EU (2015) disc-braked wheel, combined incoherently with the rail
        crossover_wavelength_m: 1.0          # m; below it the roughness replaces the AAR formula
      contact_filter:
        enabled: true                        # Hertz patch from contact.static_wheel_load_n and contact.wheel_radius_m
        rail_crown_radius_m: 0.3             # m; assumed: CHN60 head crown radius
    analysis:
      fmin_hz: 1.0                           # Hz; assumed (paper's figures)
      fmax_hz: 1200.0                        # Hz; assumed (paper's figures reach ~1 kHz)
      points: 2400                           # count; 0.5 Hz spacing
      spacing: linear
      track_method: symplectic               # symplectic (infinite track) | fem (finite cross-check)
      fem_spans: 400                         # spans of the finite rail for track_method = fem
      contact_phase_fraction: 0.5            # wheel 1 at mid-span; assumed (paper does not say)
      sensor_offset_m: 0.0                   # m; rail output at wheel 1's contact; assumed
    modes:
      spans: 40                              # assumed: docs/model.md, "Natural frequencies with frequency-dependent pads" (paper: >= 200 DOFs)
      elements_per_span: 4
      boundary: free_overhang                # assumed: half-span overhang beyond end supports
      count: 20                              # paper Fig. 7: first 20 modes
      tolerance_hz: 0.1                      # Hz; paper's iteration criterion
      max_iterations: 50
