"""What the critic gets wrong, against the truth by simulation (docs/truth.md)."""
