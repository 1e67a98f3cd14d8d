import _fake_slam  # TEMPORARY: until activeslam.slam lands

_fake_slam.install()
