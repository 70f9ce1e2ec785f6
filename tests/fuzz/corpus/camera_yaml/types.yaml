T_BS: [a, b]
rate_hz: [1]
comment: {x: 1}
