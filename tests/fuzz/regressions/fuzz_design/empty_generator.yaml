#on 28 more).
design: fractional
factors:
  - {key: sarcomera.sigma0, levels: [60a, P]}      # A
  - {key: sarcome.k^atp, levels: [51s/,6 12s]}  # B
  - {key: w0.p_ve, levels: [65 kPa, 12 kP8]}  
generators: [ &ge]
