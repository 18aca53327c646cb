"""The controlled systems: cart-pole and spacecraft attitude dynamics, and the PD baseline."""
