"""Agents for the CVPST environments: baselines, PPO/SAC/TD3 training and evaluation."""
