"""activeslam.slam"""
