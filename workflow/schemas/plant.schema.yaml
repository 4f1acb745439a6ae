# JSON schema (draft 2020-12) of the `plant:` section of config.yaml.
# Generated from the dataclasses in pplc/plant/params.py: regenerate with
#   python -m pplc.plant.params > workflow/schemas/plant.schema.yaml
# (tests/test_plant.py checks that this file and the dataclasses agree).
# Every level rejects unknown keys; every leaf has a type, a range and its default.
$schema: https://json-schema.org/draft/2020-12/schema
title: plant
type: object
description: All parameters of the embedded dredger (the ``plant:`` config section).
additionalProperties: false
default: {}
properties:
  vessel:
    type: object
    description: the dredger's machinery and geometry
    additionalProperties: false
    default: {}
    properties:
      pipeline:
        type: object
        description: suction and discharge line, slurry transport
        additionalProperties: false
        default: {}
        properties:
          discharge_diameter_m:
            type: number
            minimum: 0.2
            maximum: 1.5
            default: 0.65
            description: discharge pipe inner diameter D
          discharge_length_m:
            type: number
            minimum: 100.0
            maximum: 20000.0
            default: 2500.0
            description: floating + shore line length
          delivery_lift_m:
            type: number
            minimum: -10.0
            maximum: 50.0
            default: 5.0
            description: outlet height above the water line
          suction_diameter_m:
            type: number
            minimum: 0.2
            maximum: 1.5
            default: 0.7
            description: suction pipe inner diameter D_s
          suction_length_m:
            type: number
            minimum: 2.0
            maximum: 100.0
            default: 25.0
            description: suction pipe length L_s
          suction_mouth_below_pump_m:
            type: number
            minimum: 0.0
            maximum: 30.0
            default: 8.0
            description: 'z_s: suction mouth below pump inlet'
          suction_inlet_loss:
            type: number
            minimum: 0.0
            maximum: 10.0
            default: 0.8
            description: 'xi_in: entrance loss coefficient of the suction mouth'
          densitometer_distance_m:
            type: number
            minimum: 10.0
            maximum: 500.0
            default: 60.0
            description: densitometer distance downstream of the suction mouth
          friction_factor:
            type: number
            minimum: 0.005
            maximum: 0.05
            default: 0.011
            description: Darcy friction factor lambda for water
          durand_k:
            type: number
            minimum: 10.0
            maximum: 300.0
            default: 81.0
            description: K of the Durand heterogeneous-slurry term
          durand_term_max:
            type: number
            minimum: 1.0
            maximum: 50.0
            default: 6.0
            description: cap of K Cv psi^-1.5 (Durand is not valid far below V_c)
          critical_velocity_fl:
            type: number
            minimum: 0.3
            maximum: 2.0
            default: 0.85
            description: F_L of V_c = F_L sqrt(2 g D (s-1))
          bed_deposition_per_s:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.004
            description: fraction of line solids settling per s at V = 0
          bed_erosion_per_s:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.02
            description: fraction of the bed eroded per s at twice the erosion velocity
          bed_erosion_velocity_ratio:
            type: number
            minimum: 0.05
            maximum: 1.0
            default: 0.35
            description: a bed erodes above this fraction of V_c
          bed_resistance_gain:
            type: number
            minimum: 0.0
            maximum: 200.0
            default: 12.0
            description: friction multiplier per unit bed area fraction
          blockage_velocity_ratio:
            type: number
            minimum: 0.1
            maximum: 1.0
            default: 0.7
            description: the line blocks below this fraction of V_c ...
          blockage_time_s:
            type: number
            minimum: 1.0
            maximum: 3600.0
            default: 60.0
            description: '... held for this long'
          plug_pressure_kpa:
            type: number
            minimum: 100.0
            maximum: 20000.0
            default: 2500.0
            description: resistance of a blocked line (plug)
          plug_velocity_m_s:
            type: number
            minimum: 0.01
            maximum: 2.0
            default: 0.3
            description: velocity scale of the plug resistance
          plug_flush_time_s:
            type: number
            minimum: 1.0
            maximum: 3600.0
            default: 150.0
            description: time constant of flushing the plug (swing stopped)
          plug_clear_level:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.02
            description: the blockage is over when the plug has flushed below this
          flush_cv:
            type: number
            minimum: 0.0
            maximum: 0.2
            default: 0.02
            description: suction Cv below which the line counts as flushing
          mixing_volume_m3:
            type: number
            minimum: 1.0
            maximum: 100.0
            default: 14.0
            description: mixing zone at the cutter (lag = volume / flow)
          cv_choke:
            type: number
            minimum: 0.1
            maximum: 0.6
            default: 0.35
            description: Cv cap at the suction (choking)
          cv_mix_max:
            type: number
            minimum: 0.1
            maximum: 0.6
            default: 0.5
            description: highest Cv the mixing zone holds; the rest spills
          choke_knee_ratio:
            type: number
            minimum: 0.1
            maximum: 1.0
            default: 0.8
            description: the choking cap starts bending at this share of cv_choke
          min_velocity_m_s:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.05
            description: numerical floor of the line velocity
          cells_to_densitometer:
            type: integer
            minimum: 2
            maximum: 200
            default: 12
            description: slug cells between suction mouth and densitometer
          cells_in_line:
            type: integer
            minimum: 4
            maximum: 1000
            default: 48
            description: slug cells in the rest of the discharge line
          substeps:
            type: integer
            minimum: 1
            maximum: 100
            default: 10
            description: physics sub-steps per 1 s step
      swing:
        type: object
        description: swing geometry and winches, spud carriage, position
        additionalProperties: false
        default: {}
        properties:
          radius_m:
            type: number
            minimum: 10.0
            maximum: 200.0
            default: 60.0
            description: swing radius, spud to cutter
          arc_half_angle_deg:
            type: number
            minimum: 5.0
            maximum: 80.0
            default: 35.0
            description: swing arc is +/- this angle
          step_m:
            type: number
            minimum: 0.2
            maximum: 5.0
            default: 1.5
            description: advance per swing (step)
          carriage_stroke_m:
            type: number
            minimum: 1.0
            maximum: 12.0
            default: 4.5
            description: spud-carriage stroke; reset when full
          winch_lag_s:
            type: number
            minimum: 0.1
            maximum: 30.0
            default: 3.0
            description: first-order lag of the winches on the setpoint
          acceleration_m_s2:
            type: number
            minimum: 0.001
            maximum: 1.0
            default: 0.03
            description: acceleration limit at the cutter
          reversal_dwell_s:
            type: number
            minimum: 0.0
            maximum: 60.0
            default: 6.0
            description: stand-still at the arc end while stepping and reversing
          start_angle_share:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.8
            description: a run starts within this share of the arc
          max_speed_m_min:
            type: number
            minimum: 1.0
            maximum: 60.0
            default: 25.0
            description: highest swing-speed setpoint
          heading_deg:
            type: number
            minimum: 0.0
            maximum: 360.0
            default: 90.0
            description: dredging direction (heading at zero swing angle)
          spud_easting_m:
            type: number
            minimum: 0.0
            maximum: 1000000.0
            default: 500000.0
            description: UTM easting of the spud at the start
          spud_northing_m:
            type: number
            minimum: 0.0
            maximum: 10000000.0
            default: 5760000.0
            description: UTM northing of the spud at the start
          antenna_from_spud_m:
            type: number
            minimum: 0.0
            maximum: 200.0
            default: 45.0
            description: GPS antenna distance from the spud
          winch_pretension_kn:
            type: number
            minimum: 0.0
            maximum: 1000.0
            default: 60.0
            description: wire pretension of both swing winches
          side_force_factor:
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 0.08
            description: swing force per (E_sp x step x layer), kN/(kPa m2)
          drag_kn_per_m_min:
            type: number
            minimum: 0.0
            maximum: 50.0
            default: 2.0
            description: hull drag of the swing, kN per m/min
          wire_speed_ratio:
            type: number
            minimum: 0.1
            maximum: 2.0
            default: 0.9
            description: winch wire speed per cutter swing speed
          winch_efficiency:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.85
            description: winch drive efficiency
          winch_voltage_kv:
            type: number
            minimum: 0.2
            maximum: 11.0
            default: 0.69
            description: winch motor voltage
          winch_power_factor:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.85
            description: winch motor cos phi
          winch_idle_current_a:
            type: number
            minimum: 0.0
            maximum: 500.0
            default: 25.0
            description: winch current at stand-still
          spud_cylinder_base_bar:
            type: number
            minimum: 0.0
            maximum: 400.0
            default: 40.0
            description: carriage cylinder pressure without cutting
          spud_cylinder_bar_per_kn:
            type: number
            minimum: 0.0
            maximum: 5.0
            default: 0.25
            description: carriage cylinder pressure per kN side force
      ladder:
        type: object
        description: ladder, bank profile, ladder winch
        additionalProperties: false
        default: {}
        properties:
          depth_mean_m:
            type: number
            minimum: 2.0
            maximum: 40.0
            default: 14.0
            description: mean dredging depth below datum
          depth_amplitude_m:
            type: number
            minimum: 0.0
            maximum: 10.0
            default: 1.0
            description: amplitude of the bank profile
          profile_length_m:
            type: number
            minimum: 1.0
            maximum: 1000.0
            default: 40.0
            description: correlation length of the bank profile along the advance
          length_m:
            type: number
            minimum: 5.0
            maximum: 100.0
            default: 40.0
            description: ladder length, hinge to cutter
          hinge_depth_m:
            type: number
            minimum: 0.0
            maximum: 10.0
            default: 2.0
            description: hinge depth below the water line
          winch_speed_m_min:
            type: number
            minimum: 0.1
            maximum: 20.0
            default: 2.0
            description: ladder hoist speed (depth change)
          depth_deadband_m:
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 0.1
            description: depth error tolerated before the ladder moves
          deadband_release_ratio:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.25
            description: the ladder stops once the depth error is this share of the dead band
          hoist_weight_share:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.5
            description: share of the ladder weight on the hoist wire
          submerged_weight_kn:
            type: number
            minimum: 100.0
            maximum: 20000.0
            default: 1800.0
            description: submerged ladder weight
          reaction_factor:
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 0.3
            description: vertical cutting reaction per unit side force
          winch_efficiency:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.8
            description: ladder winch efficiency
          winch_voltage_kv:
            type: number
            minimum: 0.2
            maximum: 11.0
            default: 0.69
            description: ladder winch motor voltage
          winch_power_factor:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.85
            description: ladder winch cos phi
          winch_idle_current_a:
            type: number
            minimum: 0.0
            maximum: 500.0
            default: 15.0
            description: ladder winch holding current
          winch_wire_ratio:
            type: number
            minimum: 0.5
            maximum: 20.0
            default: 4.0
            description: wire speed per depth rate (reeving)
      cutter:
        type: object
        description: cutter head and its motor
        additionalProperties: false
        default: {}
        properties:
          rated_power_kw:
            type: number
            minimum: 50.0
            maximum: 10000.0
            default: 1000.0
            description: cutter motor rated power
          idle_fraction:
            type: number
            minimum: 0.0
            maximum: 0.5
            default: 0.15
            description: 'P_0: idle power as a fraction of rated'
          cutting_efficiency:
            type: number
            minimum: 0.2
            maximum: 1.0
            default: 0.8
            description: eta_c of P_c = P_0 + E_sp Q_cut / eta_c
          speed_rpm:
            type: number
            minimum: 5.0
            maximum: 100.0
            default: 30.0
            description: cutter speed at no load
          speed_droop:
            type: number
            minimum: 0.0
            maximum: 0.3
            default: 0.03
            description: relative speed drop at rated power
          motor_voltage_kv:
            type: number
            minimum: 0.4
            maximum: 11.0
            default: 3.3
            description: motor voltage U
          power_factor:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.86
            description: cos phi
          motor_efficiency:
            type: number
            minimum: 0.5
            maximum: 1.0
            default: 0.95
            description: eta_m
          torque_ripple:
            type: number
            minimum: 0.0
            maximum: 0.5
            default: 0.03
            description: relative torque ripple (std)
          motor_room_above_air_degc:
            type: number
            minimum: -20.0
            maximum: 60.0
            default: 12.0
            description: motor room temperature above the air temperature
          winding_rise_degc:
            type: number
            minimum: 0.0
            maximum: 200.0
            default: 80.0
            description: winding temperature rise at rated current
          winding_time_s:
            type: number
            minimum: 10.0
            maximum: 20000.0
            default: 1200.0
            description: winding thermal time constant
          gearbox_rise_degc:
            type: number
            minimum: 0.0
            maximum: 150.0
            default: 35.0
            description: gearbox oil rise at rated power
          gearbox_time_s:
            type: number
            minimum: 10.0
            maximum: 50000.0
            default: 2400.0
            description: gearbox thermal time constant
          bearing_rise_degc:
            type: number
            minimum: 0.0
            maximum: 150.0
            default: 15.0
            description: underwater bearing rise at rated power
          bearing_time_s:
            type: number
            minimum: 10.0
            maximum: 50000.0
            default: 900.0
            description: bearing thermal time constant
      ladder_pump:
        type: object
        description: underwater (ladder) pump, 3.3 kV motor
        additionalProperties: false
        default: {}
        properties:
          shutoff_head_m:
            type: number
            minimum: 5.0
            maximum: 200.0
            default: 38.0
            description: 'H0: water head at zero flow and nominal speed'
          head_coeff_s2_m5:
            type: number
            minimum: 0.0
            maximum: 100.0
            default: 4.0
            description: k of H = (n/n0)^2 H0 - k Q^2
          speed_rpm:
            type: number
            minimum: 50.0
            maximum: 2000.0
            default: 400.0
            description: 'n0: nominal speed'
          speed_slip:
            type: number
            minimum: 0.0
            maximum: 0.1
            default: 0.01
            description: relative speed drop at rated power
          efficiency:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.735
            description: pump efficiency eta
          solids_factor_slope:
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 0.5
            description: head derating per unit Cv
          solids_factor_min:
            type: number
            minimum: 0.5
            maximum: 1.0
            default: 0.85
            description: lowest solids head factor
          rated_power_kw:
            type: number
            minimum: 50.0
            maximum: 10000.0
            default: 1000.0
            description: motor rated power
          motor_voltage_kv:
            type: number
            minimum: 0.4
            maximum: 11.0
            default: 3.3
            description: motor voltage U
          power_factor:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.86
            description: cos phi
          motor_efficiency:
            type: number
            minimum: 0.5
            maximum: 1.0
            default: 0.95
            description: eta_m
          cavitation_vacuum_kpa:
            type: number
            minimum: 20.0
            maximum: 100.0
            default: 80.0
            description: vacuum above which the pump cavitates
          cavitation_head_loss_per_kpa:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.05
            description: relative head lost per kPa above that
          cavitation_min_head_share:
            type: number
            minimum: 0.0
            maximum: 1.0
            default: 0.2
            description: head left at worst when cavitating
          winding_rise_degc:
            type: number
            minimum: 0.0
            maximum: 200.0
            default: 60.0
            description: winding rise at rated current
          winding_time_s:
            type: number
            minimum: 10.0
            maximum: 20000.0
            default: 1500.0
            description: winding thermal time constant
      main_pump:
        type: object
        description: diesel-driven main pump
        additionalProperties: false
        default: {}
        properties:
          shutoff_head_m:
            type: number
            minimum: 5.0
            maximum: 300.0
            default: 89.0
            description: 'H0: water head at zero flow and nominal speed'
          head_coeff_s2_m5:
            type: number
            minimum: 0.0
            maximum: 200.0
            default: 10.0
            description: k of H = (n/n0)^2 H0 - k Q^2
          speed_rpm:
            type: number
            minimum: 50.0
            maximum: 2000.0
            default: 300.0
            description: 'n0: nominal pump speed'
          efficiency:
            type: number
            minimum: 0.3
            maximum: 1.0
            default: 0.84
            description: pump efficiency eta
          solids_factor_slope:
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 0.5
            description: head derating per unit Cv
          solids_factor_min:
            type: number
            minimum: 0.5
            maximum: 1.0
            default: 0.85
            description: lowest solids head factor
          gear_ratio:
            type: number
            minimum: 1.0
            maximum: 20.0
            default: 3.333
            description: engine speed per pump speed
          gear_efficiency:
            type: number
            minimum: 0.5
            maximum: 1.0
            default: 0.97
            description: gearbox efficiency
          engine_rated_power_kw:
            type: number
            minimum: 100.0
            maximum: 20000.0
            default: 2600.0
            description: diesel rated power
          engine_speed_rpm:
            type: number
            minimum: 100.0
            maximum: 3000.0
            default: 1000.0
            description: engine nominal speed
          governor_droop:
            type: number
            minimum: 0.0
            maximum: 0.2
            default: 0.04
            description: relative speed drop at rated load
          engine_time_s:
            type: number
            minimum: 0.1
            maximum: 60.0
            default: 3.0
            description: engine speed time constant
          fuel_sfc_g_kwh:
            type: number
            minimum: 100.0
            maximum: 400.0
            default: 205.0
            description: specific fuel consumption
          fuel_density_kg_l:
            type: number
            minimum: 0.7
            maximum: 1.0
            default: 0.85
            description: fuel density
          exhaust_base_degc:
            type: number
            minimum: 0.0
            maximum: 400.0
            default: 120.0
            description: exhaust temperature above air at zero load
          exhaust_rise_degc:
            type: number
            minimum: 0.0
            maximum: 600.0
            default: 280.0
            description: exhaust temperature rise at rated load
          exhaust_time_s:
            type: number
            minimum: 1.0
            maximum: 3600.0
            default: 60.0
            description: exhaust thermal time constant
          charge_air_rise_kpa:
            type: number
            minimum: 0.0
            maximum: 600.0
            default: 260.0
            description: charge-air pressure at rated load
          suction_riser_length_m:
            type: number
            minimum: 0.0
            maximum: 200.0
            default: 35.0
            description: pipe from ladder pump to main pump
      alarms:
        type: object
        description: alarm limits of the five safety concerns
        additionalProperties: false
        default: {}
        properties:
          density_high_t_m3:
            type: number
            minimum: 1.05
            maximum: 2.0
            default: 1.45
            description: density alarm, t/m3 (Cv about 26 %)
          cutter_current_high_a:
            type: number
            minimum: 10.0
            maximum: 2000.0
            default: 170.0
            description: cutter motor current alarm
          pump_current_high_a:
            type: number
            minimum: 10.0
            maximum: 2000.0
            default: 180.0
            description: underwater-pump motor current alarm
          vacuum_high_kpa:
            type: number
            minimum: 10.0
            maximum: 100.0
            default: 65.0
            description: suction vacuum alarm
          velocity_low_ratio:
            type: number
            minimum: 0.5
            maximum: 2.0
            default: 1.1
            description: velocity alarm below this multiple of V_c
  soil:
    type: object
    description: the soil being dredged
    additionalProperties: false
    default: {}
    properties:
      water_density_t_m3:
        type: number
        minimum: 0.99
        maximum: 1.1
        default: 1.025
        description: rho_w
      solids_density_t_m3:
        type: number
        minimum: 1.5
        maximum: 3.5
        default: 2.65
        description: rho_s
      porosity:
        type: number
        minimum: 0.1
        maximum: 0.8
        default: 0.4
        description: in-situ porosity n
      d50_mm:
        type: number
        minimum: 0.01
        maximum: 20.0
        default: 0.2
        description: median grain size
      layer_mean_m:
        type: number
        minimum: 0.1
        maximum: 5.0
        default: 1.5
        description: mean layer thickness h_layer
      layer_std_m:
        type: number
        minimum: 0.0
        maximum: 2.0
        default: 0.25
        description: std of the layer-thickness field
      layer_min_m:
        type: number
        minimum: 0.05
        maximum: 5.0
        default: 0.8
        description: thinnest layer
      layer_max_m:
        type: number
        minimum: 0.1
        maximum: 8.0
        default: 2.0
        description: thickest layer
      energy_mean_kpa:
        type: number
        minimum: 10.0
        maximum: 5000.0
        default: 440.0
        description: mean specific cutting energy E_sp
      energy_std_kpa:
        type: number
        minimum: 0.0
        maximum: 2000.0
        default: 160.0
        description: std of the E_sp field
      energy_min_kpa:
        type: number
        minimum: 1.0
        maximum: 5000.0
        default: 200.0
        description: lowest E_sp
      energy_max_kpa:
        type: number
        minimum: 10.0
        maximum: 5000.0
        default: 1200.0
        description: highest E_sp outside lenses
      lenses_per_100m:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 0.45
        description: hard clay lenses per 100 m of advance
      lens_energy_kpa:
        type: number
        minimum: 10.0
        maximum: 10000.0
        default: 1800.0
        description: peak E_sp of a lens
      lens_length_m:
        type: number
        minimum: 0.1
        maximum: 100.0
        default: 6.0
        description: lens radius along the advance
      lens_width_deg:
        type: number
        minimum: 0.1
        maximum: 90.0
        default: 8.0
        description: lens radius along the swing arc
      lens_size_spread:
        type: number
        minimum: 0.0
        maximum: 0.9
        default: 0.4
        description: lens radii vary by +/- this share
      angle_correlation_deg:
        type: number
        minimum: 0.5
        maximum: 180.0
        default: 10.0
        description: correlation length of the fields over the swing angle
      advance_correlation_m:
        type: number
        minimum: 0.5
        maximum: 1000.0
        default: 12.0
        description: correlation length of the fields over the advance
      field_modes:
        type: integer
        minimum: 4
        maximum: 512
        default: 24
        description: random Fourier modes per field
      field_length_m:
        type: number
        minimum: 100.0
        maximum: 100000.0
        default: 3000.0
        description: advance over which lenses are laid out (then repeat)
      spill_min:
        type: number
        minimum: 0.0
        maximum: 0.9
        default: 0.05
        description: spillage at very low swing speed
      spill_max:
        type: number
        minimum: 0.0
        maximum: 0.95
        default: 0.3
        description: spillage at very high swing speed
      spill_speed_m_min:
        type: number
        minimum: 1.0
        maximum: 100.0
        default: 25.0
        description: swing speed (at rated cutter rpm) of the spillage rise
      debris_per_hour:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 1.5
        description: debris/clay balls clogging the suction mouth, per hour
      debris_inlet_loss:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 1.2
        description: mean extra inlet loss coefficient of a clog
      debris_decay_s:
        type: number
        minimum: 1.0
        maximum: 3600.0
        default: 60.0
        description: time constant of a clog clearing
      debris_large_share:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.12
        description: share of clogs that are large (stones, clay balls)
      debris_large_inlet_loss:
        type: number
        minimum: 0.0
        maximum: 50.0
        default: 7.0
        description: mean extra inlet loss of a large clog
      debris_large_spread:
        type: number
        minimum: 0.0
        maximum: 0.9
        default: 0.4
        description: large clogs vary by +/- this share
  operator:
    type: object
    description: the human operator model
    additionalProperties: false
    default: {}
    properties:
      target_cv_pct:
        type: number
        minimum: 1.0
        maximum: 35.0
        default: 18.0
        description: concentration the operator aims for
      cv_band_pct:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 0.5
        description: dead band around the target
      aggressiveness:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.5
        description: 'mean personality: 0 careful, 1 aggressive'
      attention:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.7
        description: 'mean personality: 0 distracted, 1 attentive'
      personality_spread:
        type: number
        minimum: 0.0
        maximum: 0.5
        default: 0.1
        description: std of the seeded personality around the means
      warn_scale_careful:
        type: number
        minimum: 0.0
        maximum: 5.0
        default: 1.5
        description: warning margins are multiplied by this at aggressiveness 0 ...
      warn_scale_aggressive:
        type: number
        minimum: 0.0
        maximum: 5.0
        default: 0.5
        description: '... and by this at aggressiveness 1'
      max_speed_scale_careful:
        type: number
        minimum: 0.1
        maximum: 2.0
        default: 0.85
        description: max_speed_m_min is multiplied by this at aggressiveness 0 ...
      max_speed_scale_aggressive:
        type: number
        minimum: 0.1
        maximum: 2.0
        default: 1.15
        description: '... and by this at aggressiveness 1'
      look_scale_distracted:
        type: number
        minimum: 0.1
        maximum: 5.0
        default: 1.3
        description: look intervals are multiplied by this at attention 0 ...
      look_scale_attentive:
        type: number
        minimum: 0.1
        maximum: 5.0
        default: 0.7
        description: '... and by this at attention 1'
      lapse_scale_distracted:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 1.5
        description: lapse rate is multiplied by this at attention 0 ...
      lapse_scale_attentive:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 0.5
        description: '... and by this at attention 1'
      look_min_s:
        type: number
        minimum: 0.5
        maximum: 60.0
        default: 2.0
        description: shortest interval between looks at the displays
      look_max_s:
        type: number
        minimum: 0.5
        maximum: 120.0
        default: 6.0
        description: longest interval between looks
      reaction_min_s:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 3.0
        description: shortest reaction delay
      reaction_max_s:
        type: number
        minimum: 0.0
        maximum: 120.0
        default: 10.0
        description: longest reaction delay
      fatigue_per_hour:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.04
        description: relative lengthening of reactions per hour on shift
      lapses_per_hour:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 2.0
        description: attention lapses per hour at attention 0.5
      lapse_min_s:
        type: number
        minimum: 0.0
        maximum: 600.0
        default: 20.0
        description: shortest lapse
      lapse_max_s:
        type: number
        minimum: 0.0
        maximum: 1200.0
        default: 60.0
        description: longest lapse
      slow_min_pct:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 20.0
        description: cut near an alarm, aggressive operator
      slow_max_pct:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 50.0
        description: cut near an alarm, careful operator
      speedup_min_pct:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 5.0
        description: nudge up when low and calm, careful operator
      speedup_max_pct:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 10.0
        description: nudge up when low and calm, aggressive operator
      trim_pct:
        type: number
        minimum: 0.0
        maximum: 50.0
        default: 5.0
        description: nudge down when above the target band
      trend_horizon_s:
        type: number
        minimum: 0.0
        maximum: 120.0
        default: 12.0
        description: how far ahead the operator extrapolates trends
      trend_window_s:
        type: number
        minimum: 1.0
        maximum: 120.0
        default: 10.0
        description: the operator judges trends over this window
      display_smoothing_s:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 3.0
        description: the operator reads displays as a trend line smoothed over this
      warn_density_t_m3:
        type: number
        minimum: 0.0
        maximum: 0.3
        default: 0.015
        description: density warning margin below its alarm (at aggressiveness 0.5)
      warn_cutter_current_a:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 18.0
        description: cutter current warning margin
      warn_pump_current_a:
        type: number
        minimum: 0.0
        maximum: 100.0
        default: 3.0
        description: pump current warning margin
      warn_vacuum_kpa:
        type: number
        minimum: 0.0
        maximum: 40.0
        default: 4.0
        description: vacuum warning margin
      warn_velocity_m_s:
        type: number
        minimum: 0.0
        maximum: 2.0
        default: 0.08
        description: velocity warning margin above its alarm
      calm_factor:
        type: number
        minimum: 1.0
        maximum: 10.0
        default: 2.0
        description: all counts as calm beyond this many warning margins from the alarms
      calm_after_slow_s:
        type: number
        minimum: 0.0
        maximum: 600.0
        default: 30.0
        description: no speeding up this long after slowing down
      push_probability:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.3
        description: chance (at aggressiveness 0.5) that a warning is knowingly ridden out
      push_min_s:
        type: number
        minimum: 0.0
        maximum: 300.0
        default: 10.0
        description: shortest ride-out of a warning
      push_max_s:
        type: number
        minimum: 0.0
        maximum: 600.0
        default: 30.0
        description: longest ride-out of a warning
      min_speed_m_min:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 3.0
        description: lowest setpoint while dredging
      max_speed_m_min:
        type: number
        minimum: 1.0
        maximum: 60.0
        default: 20.0
        description: highest setpoint the operator uses (aggressiveness 0.5)
      resume_speed_m_min:
        type: number
        minimum: 0.0
        maximum: 30.0
        default: 8.0
        description: setpoint after a flush (or a stop from standstill)
      resume_spread:
        type: number
        minimum: 0.0
        maximum: 0.9
        default: 0.15
        description: resume speeds vary by this share
      start_speed_min_m_min:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 9.0
        description: a run starts swinging between this ...
      start_speed_max_m_min:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 14.0
        description: '... and this speed'
      max_pending_nudges:
        type: integer
        minimum: 1
        maximum: 10
        default: 2
        description: nudges the operator has decided but not yet made, at most
      step_stop_probability:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.35
        description: chance of the operator's own stepping stop at an arc end (carriage resets are the
          procedure's)
      step_stop_min_s:
        type: number
        minimum: 0.0
        maximum: 1800.0
        default: 60.0
        description: shortest stepping stop
      step_stop_max_s:
        type: number
        minimum: 0.0
        maximum: 3600.0
        default: 180.0
        description: longest stepping stop
      blockage_velocity_ratio:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.5
        description: displayed velocity / V_c taken as a blockage
      blockage_detect_s:
        type: integer
        minimum: 1
        maximum: 600
        default: 5
        description: seconds of collapsed flow before the operator calls it a blockage
      flush_velocity_ratio:
        type: number
        minimum: 0.5
        maximum: 3.0
        default: 1.05
        description: flushing is done when the velocity stays above this multiple of V_c for flush_min_s
          to flush_max_s
      flush_min_s:
        type: number
        minimum: 0.0
        maximum: 3600.0
        default: 180.0
        description: shortest such time
      flush_max_s:
        type: number
        minimum: 0.0
        maximum: 7200.0
        default: 420.0
        description: longest such time
  procedure:
    type: object
    description: stops the dredging procedure imposes (carriage resets, anchor moves)
    additionalProperties: false
    default: {}
    properties:
      carriage_reset_min_s:
        type: number
        minimum: 0.0
        maximum: 3600.0
        default: 60.0
        description: shortest carriage reset (spuds changed, carriage back), swing held at zero
      carriage_reset_max_s:
        type: number
        minimum: 0.0
        maximum: 3600.0
        default: 180.0
        description: longest carriage reset
      anchor_moves_per_12h:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 1.5
        description: anchor moves per 12 h shift (on a seeded schedule)
      anchor_move_min_s:
        type: number
        minimum: 0.0
        maximum: 7200.0
        default: 600.0
        description: shortest anchor move, swing held at zero
      anchor_move_max_s:
        type: number
        minimum: 0.0
        maximum: 7200.0
        default: 1200.0
        description: longest anchor move
      anchor_first_min_share:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.15
        description: the first anchor move comes after at least this share of the mean gap
      anchor_gap_spread:
        type: number
        minimum: 0.0
        maximum: 0.99
        default: 0.5
        description: gaps between anchor moves vary by +/- this share
  sensors:
    type: object
    description: imperfections of the monitoring system
    additionalProperties: false
    default: {}
    properties:
      noise_scale:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 1.0
        description: multiplies every channel's white-noise std
      vibration_share:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.35
        description: share of the noise that is the common hull vibration
      vibration_time_s:
        type: number
        minimum: 0.1
        maximum: 600.0
        default: 2.0
        description: correlation time of the hull vibration
      densitometer_noise_t_m3:
        type: number
        minimum: 0.0
        maximum: 0.1
        default: 0.01
        description: gamma densitometer noise std
      densitometer_lag_s:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 3.0
        description: gamma densitometer time constant
      quantisation:
        type: boolean
        default: true
        description: round each channel to its resolution
      dropouts_per_channel_hour:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 0.2
        description: NaN runs per channel and hour
      dropout_min_s:
        type: integer
        minimum: 1
        maximum: 3600
        default: 1
        description: shortest dropout
      dropout_max_s:
        type: integer
        minimum: 1
        maximum: 3600
        default: 30
        description: longest dropout
      spikes_per_channel_hour:
        type: number
        minimum: 0.0
        maximum: 360.0
        default: 0.3
        description: single-sample spikes per analog channel and hour
      spike_min_span:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 0.3
        description: smallest spike, in units of the channel's span
      spike_max_span:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 1.0
        description: largest spike, in units of the channel's span
      stuck_per_hour:
        type: number
        minimum: 0.0
        maximum: 60.0
        default: 0.25
        description: stuck-sensor episodes per hour (all channels together)
      stuck_min_s:
        type: integer
        minimum: 1
        maximum: 36000
        default: 120
        description: shortest stuck episode
      stuck_max_s:
        type: integer
        minimum: 1
        maximum: 36000
        default: 1200
        description: longest stuck episode
  environment:
    type: object
    description: tide, weather, engine setpoint
    additionalProperties: false
    default: {}
    properties:
      tide_amplitude_m:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 1.0
        description: semi-diurnal tide amplitude
      tide_period_h:
        type: number
        minimum: 1.0
        maximum: 48.0
        default: 12.42
        description: tide period
      tide_overtide_ratio:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.15
        description: quarter-diurnal overtide, share of the tide amplitude
      wind_mean_m_s:
        type: number
        minimum: 0.0
        maximum: 40.0
        default: 6.0
        description: mean wind speed
      wind_std_m_s:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 2.0
        description: std of the wind speed
      wave_height_mean_m:
        type: number
        minimum: 0.0
        maximum: 5.0
        default: 0.5
        description: mean significant wave height
      air_temp_mean_degc:
        type: number
        minimum: -30.0
        maximum: 45.0
        default: 12.0
        description: mean air temperature
      air_temp_daily_degc:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 4.0
        description: daily air temperature amplitude
      air_temp_peak_hour:
        type: number
        minimum: 0.0
        maximum: 24.0
        default: 15.0
        description: hour of the daily air temperature maximum
      air_temp_wander_degc:
        type: number
        minimum: 0.0
        maximum: 10.0
        default: 0.5
        description: std of the air temperature wander
      air_temp_wander_time_s:
        type: number
        minimum: 1.0
        maximum: 86400.0
        default: 1800.0
        description: correlation time of the air temperature wander
      water_temp_degc:
        type: number
        minimum: -2.0
        maximum: 35.0
        default: 11.0
        description: water temperature
      water_temp_daily_share:
        type: number
        minimum: 0.0
        maximum: 1.0
        default: 0.1
        description: daily water temperature amplitude, share of the air one
      water_temp_wander_degc:
        type: number
        minimum: 0.0
        maximum: 5.0
        default: 0.15
        description: std of the water temperature wander
      water_temp_wander_time_s:
        type: number
        minimum: 1.0
        maximum: 86400.0
        default: 7200.0
        description: correlation time of the water temperature wander
      air_pressure_hpa:
        type: number
        minimum: 950.0
        maximum: 1060.0
        default: 1013.0
        description: mean air pressure
      engine_setpoint_changes_per_hour:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 0.3
        description: main-engine speed setpoint changes per hour
      engine_setpoint_step_pct:
        type: number
        minimum: 0.0
        maximum: 20.0
        default: 1.5
        description: std of one engine setpoint change
      engine_setpoint_range_pct:
        type: number
        minimum: 0.0
        maximum: 30.0
        default: 5.0
        description: engine setpoint stays within this below rated
