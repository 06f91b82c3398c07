"""Agents for the CVPST environments: baselines, PPO training and evaluation."""
