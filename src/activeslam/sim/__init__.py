"""activeslam.sim"""
