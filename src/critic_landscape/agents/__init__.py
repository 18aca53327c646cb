"""The ADHDP agent: networks, the compiled update kernel, its torch reference, training, evaluation."""
