"""The prey's brain: the Pavlovian net and its evolution, the actor-critic, the
Monte-Carlo planner and the arbitrator, and the agent that combines them."""
