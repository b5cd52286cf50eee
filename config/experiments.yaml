# Single-vehicle experiments of thesis chapters 3-4 (tsquad validate / step / sine).
/**:
  ros__parameters:
    validate:                # section 3.5: PRBS on every rotor speed, open loop from hover
      duration_s: 1.0        # horizon: the open-loop vehicle drifts; 1 s keeps it near hover
      dt_s: 0.001
      prbs_bit_s: 0.01       # PRBS clock period (one bit), s
      prbs_amplitude: 0.005  # omega = omega_eq (1 +/- amplitude), eq. 3.18
      seed: 7                # fixed, so runs repeat
    step:                    # section 4.4.1 a
      target_m: [3.0, 4.0, 5.0]
      yaw_deg: 60.0
      duration_s: 10.0
      dt_s: 0.001
    sine:                    # section 4.4.1 b; the thesis gives no A, omega, phi: these are ours
      amplitude_m: [1.0, 1.0, 0.5]
      omega_rad_s: [0.5, 0.5, 0.5]
      phase_rad: [0.0, 1.5707963267948966, 0.0]
      offset_m: [0.0, -1.0, 1.0]
      yaw_deg: 0.0
      duration_s: 30.0
      transient_s: 5.0       # metrics are taken after this
      dt_s: 0.001
    # tsquad formation's choices when neither its command line nor the scenario file says (issue 34):
    # pdc_i = PDC-LQR with integral action (docs/integral.md); anchored = the offset law evaluated at
    # each follower's own slot, with the spacing spring, and prediction over a modelled network
    # (--comm-*); docs/formation.md "Anchored law" has the measurements behind the choice. tsquad compare
    # ignores these and flies the thesis's pdc and its law as printed; `--controller pdc --law thesis
    # --spacing-spring 0 --delay-compensation none` does the same by hand. (tsquad step / sine, the
    # thesis's chapter 4, fly pdc unless --controller says otherwise.)
    formation:
      controller: pdc_i
      law: anchored
      k_spacing: 0.3
      delay_compensation: predict
