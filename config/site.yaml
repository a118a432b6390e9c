# symtrack monitoring-node parameter file for one wayside site.
# Physics: the paper-reconstruction set of config/paper.yaml (see the comments there for
# the origin of each value). The node: section at the end configures the ROS 2 node:
# names, topics, QoS, the monitoring pipeline and MCAP recording. Units are SI and part of
# every key name. Run: symtrack node --params-file config/site.yaml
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
      extrapolate: formula                   # assumed: the paper's rail results reach ~1 kHz, far past lambda_min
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
    node:
      name: symtrack                         # ROS node base name
      namespace: /wayside                    # ROS namespace: the node is /wayside/symtrack
      sensors: [rail_z_1, rail_z_2]          # ids of sensors publishing symtrack_msgs/AccelerationBlock
      # imu:                                 # sensors publishing sensor_msgs/Imu, one sample per message:
      #   rail_imu_3:                        #   sensor id
      #     topic: /wayside/imu_3            #   its topic
      #     axis: z                          #   x | y | z of linear_acceleration
      #     sample_rate_hz: 1000.0           #   Hz; nominal, checked against the header stamps
      topics:
        acceleration: /symtrack/acceleration       # in:  symtrack_msgs/AccelerationBlock (all block sensors)
        train_passage: /symtrack/train_passage     # in:  symtrack_msgs/TrainPassage
        track_state: /symtrack/track_state         # in:  symtrack_msgs/TrackState
        predicted_bands: /symtrack/predicted_bands # out: symtrack_msgs/PsdBands at passage start
        measured_bands: /symtrack/measured_bands   # out: symtrack_msgs/PsdBands at passage end
        spectrum_deviation: /symtrack/spectrum_deviation  # out: symtrack_msgs/SpectrumDeviation
        diagnostics: /diagnostics                  # out: diagnostic_msgs/DiagnosticArray, every tick_s
      qos:
        sensor_data: {reliability: best_effort, durability: volatile, depth: 100}  # blocks, Imu
        events: {reliability: reliable, durability: volatile, depth: 10}           # passages
        track_state: {reliability: reliable, durability: transient_local, depth: 1} # latched: a restarted node gets it
        outputs: {reliability: reliable, durability: volatile, depth: 10}          # bands, deviations, diagnostics
      pipeline:
        output: rail_sensor_accel            # prediction output compared with the sensors
        fmin_hz: 1.0                         # Hz; prediction grid (log-spaced)
        fmax_hz: 2500.0                      # Hz
        points: 2048                         # count
        tick_s: 1.0                          # s; diagnostics period
        stale_timeout_s: 5.0                 # s; a sensor silent this long is STALE
        finalize_delay_s: 1.0                # s; evaluate a passage this long after its end
        retention_s: 60.0                    # s; keep unused blocks this long
      recording:
        enabled: true
        dir: recordings                      # relative to the working directory
        prefix: symtrack                     # files <prefix>_<UTC time>_<n>.mcap
        compression: zstd                    # zstd | lz4 | none
        chunk_size_bytes: 1048576            # bytes (uncompressed)
        max_file_bytes: 268435456            # bytes; rotate after this size (256 MiB, the default; 0 = never)
        max_file_duration_s: 900.0           # s; rotate every 15 min (the default; 0 = never)
        flush_interval_s: 2.0                # s; a crash loses at most this much
    wayside:                                 # fixed rail sensors for the pass-by prediction (predict --wayside ID)
      sensors:
        rail_z_1: {chainage_m: 1234.5, span_fraction: 0.5, sample_rate_hz: 12800.0, lead_m: 4.0, trail_m: 4.0}   # mid-span
        rail_z_2: {chainage_m: 1234.7142, span_fraction: 0.0, sample_rate_hz: 12800.0, lead_m: 4.0, trail_m: 4.0} # over a rail seat
      truncation_db: 60.0                    # dB; influence line cut where |H| has decayed this much
      points_per_span: 16                    # receptance table points per span
      time_samples_per_span: 4               # evolutionary PSD time samples per span passed
      max_spans: 120
      parametric: true                       # sleeper-passing lines n*v/l
