"""indices: what a landscape surface's shape says (sharpness, basin area, log kappa, shape) and the
indices job's file edge."""
