"""activeslam.report"""
