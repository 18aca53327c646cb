"""forecast: the pre-registered landmark study (docs/forecast_protocol.md): what predicts a
seed's outcome within one configuration beyond what the user already sees."""
