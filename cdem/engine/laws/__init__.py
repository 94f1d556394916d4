"""The interaction laws, each written once: contact (unilateral, Coulomb) and cohesion
(breakable spring-dashpots)."""
