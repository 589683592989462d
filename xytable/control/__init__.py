"""The controller: converters and the cascade servo, and the compensators u_c."""
