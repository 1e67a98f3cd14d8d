"""activeslam.world"""
