"""activeslam.vdp"""
