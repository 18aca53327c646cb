"""curvature: the full-space Hessian of a critic, the share of its curvature each plane sees, and
top-k eigenpairs from Hessian-vector products (Lanczos)."""
