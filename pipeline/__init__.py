"""Monte Carlo robustness studies of a rocket-powered descent vehicle's flight controllers."""
