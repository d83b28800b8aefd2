//! Controller design: discrete transfer functions, PID, root locus, ultimate point, tuning
//! rules and loop analysis (DESIGN.md §3: PID C(z) = kp + ki·Ts/(z−1) + kd·(z−1)/Ts, extra
//! integrator Ts/(z−1), root locus of 1 + K·L(z)).
