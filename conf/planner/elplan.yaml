# PPP's planner: Perturb-Configuration when the maximal precedence graph has a cycle, then LPLAN.
name: elplan
limit: null        # Plan() calls per problem; null = n**3 (our reading of the paper)
eps: 3.0           # perturbation radius in cells (3 robot diameters), Euclidean on anchors
transit_cost: 1
push_cost: 1
contacts: components  # Plan()'s contacts: components (one recursion per free-space component) | all | literal
dead_ends: true       # memoize Plan() nodes whose whole subtree failed (beyond the paper)
