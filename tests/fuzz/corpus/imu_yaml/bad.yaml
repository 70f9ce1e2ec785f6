rate_hz: .nan
- x
