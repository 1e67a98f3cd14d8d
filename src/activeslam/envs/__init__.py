"""activeslam.envs"""
