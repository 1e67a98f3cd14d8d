import numpy as np
import pytest
import yaml

from activeslam.errors import WorldError
from activeslam.world import OccupancyMap, load_world, read_map, world_from_map, write_map


def _random_map(seed=0):
    rng = np.random.default_rng(seed)
    data = rng.choice(np.array([-1, 0, 100], dtype=np.int8), size=(23, 31))
    return OccupancyMap(data, 0.05, (-1.25, 2.5, 0.3))


def test_trinary_round_trip(tmp_path):
    occ = _random_map()
    path = write_map(occ, tmp_path / "m.yaml")
    back = read_map(path)
    np.testing.assert_array_equal(back.data, occ.data)
    assert back.resolution == occ.resolution
    assert back.origin == pytest.approx(occ.origin)


def test_scale_round_trip_keeps_probabilities(tmp_path):
    rng = np.random.default_rng(1)
    data = rng.integers(0, 101, size=(10, 12)).astype(np.int8)
    data[0, :3] = -1
    occ = OccupancyMap(data, 0.1)
    back = read_map(write_map(occ, tmp_path / "s.yaml", mode="scale"))
    # map_server's scale mode: 0 below free_thresh, 100 above occupied_thresh, linear between.
    p = np.round(255 * (1 - data[data >= 0] / 100.0)) / 255.0
    p = 1 - p
    expect = np.where(
        p > 0.65, 100, np.where(p < 0.196, 0, np.round(99 * (p - 0.196) / (0.65 - 0.196)))
    )
    np.testing.assert_array_equal(back.data[data >= 0], expect.astype(np.int8))
    assert np.all(back.data[data < 0] == -1)


def test_negate_flips_meaning(tmp_path):
    occ = OccupancyMap(np.array([[0, 100], [100, 0]], dtype=np.int8), 0.05)
    path = write_map(occ, tmp_path / "n.yaml")
    text = path.read_text().replace("negate: 0", "negate: 1")
    path.write_text(text)
    back = read_map(path)
    np.testing.assert_array_equal(back.data, np.array([[100, 0], [0, 100]], dtype=np.int8))


def test_image_row_zero_is_top(tmp_path):
    data = np.zeros((4, 5), dtype=np.int8)
    data[0, 0] = 100  # bottom-left cell (row 0 = bottom in OccupancyMap)
    write_map(OccupancyMap(data, 0.05), tmp_path / "o.yaml")
    from PIL import Image

    img = np.asarray(Image.open(tmp_path / "o.pgm"))
    assert img[-1, 0] == 0 and img[0, 0] == 254


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("resolution", "-0.05", "resolution"),
        ("resolution", "abc", "resolution"),
        ("origin", "[1, 2]", "origin"),
        ("negate", "2", "negate"),
        ("mode", "weird", "mode"),
        ("free_thresh", "0.9", "free_thresh"),
    ],
)
def test_bad_fields_name_the_file_and_field(tmp_path, field, value, needle):
    path = write_map(_random_map(), tmp_path / "b.yaml")
    meta = yaml.safe_load(path.read_text())
    meta[field] = yaml.safe_load(value)
    path.write_text(yaml.safe_dump(meta))
    with pytest.raises(WorldError, match=needle) as err:
        read_map(path)
    assert str(path) in str(err.value)


def test_missing_image_and_missing_file(tmp_path):
    path = write_map(_random_map(), tmp_path / "c.yaml")
    (tmp_path / "c.pgm").unlink()
    with pytest.raises(WorldError, match="image"):
        read_map(path)
    with pytest.raises(WorldError, match="cannot read"):
        read_map(tmp_path / "absent.yaml")
    (tmp_path / "bad.yaml").write_text("image: [unclosed")
    with pytest.raises(WorldError, match="bad.yaml"):
        read_map(tmp_path / "bad.yaml")


def test_turtlebot3_map(shared_data):
    path = shared_data / "maps" / "turtlebot3_world" / "map.yaml"
    occ = read_map(path)
    assert occ.data.shape == (384, 384)
    assert occ.resolution == pytest.approx(0.05)
    assert occ.origin == pytest.approx((-10.0, -10.0, 0.0))
    values = set(np.unique(occ.data).tolist())
    assert values <= {-1, 0, 100} and {0, 100} <= values
    world = load_world(str(path))
    # The TurtleBot3 world's free arena is about 4 m across, centred near the origin.
    free = world.free_poses(0.0)
    assert 5 < len(free) * 0.05**2 < 30
    assert np.abs(free.mean(axis=0)).max() < 1.0
    assert world.is_free(*world.spawns[0][:2])


def test_world_from_map_marks_unknown_as_obstacle():
    occ = OccupancyMap(np.array([[0, -1, 100, 0, 0]] * 3, dtype=np.int8), 1.0)
    world = world_from_map(occ)
    np.testing.assert_array_equal(world.occupied[0], [False, True, True, False, False])
