"""Whether the frozen actor at an episode end holds the plant (docs/closed_loop.md): its region
of attraction over a seeded spread of starts, the linearised one-step closed-loop map at its
fixed point (spacecraft), the cart-pole relay loop's limit cycle, and their file."""
