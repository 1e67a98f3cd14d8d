"""activeslam.agents"""
