"""activeslam.robustness"""
