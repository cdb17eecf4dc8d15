# LPLAN alone: the precedence-guided search of push orders, no perturbation (options as elplan's).
name: lplan
