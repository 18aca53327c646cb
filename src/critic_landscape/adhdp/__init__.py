"""The ADHDP agent: networks and their set-up, the compiled update kernel, its torch reference,
training, evaluation."""
