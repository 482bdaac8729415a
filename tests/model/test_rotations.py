"""One rotation at a time, as SciPy's Rotation computes it: the same quaternion (and sign) of
a rotation matrix, the same matrix of a quaternion and of a rotation vector, small angles
included."""

import numpy as np
from scipy.spatial.transform import Rotation

from hpe_cli.model.rotations import matrix_of_rotvec, matrix_of_xyzw, quaternion_xyzw


def test_the_quaternion_of_a_matrix_is_scipys():
    for m in Rotation.random(2000, random_state=3).as_matrix():
        assert np.allclose(quaternion_xyzw(m), Rotation.from_matrix(m).as_quat(), atol=1e-15)


def test_the_matrix_of_a_quaternion_is_scipys_normalised_or_not():
    rng = np.random.default_rng(1)
    for q in rng.normal(size=(2000, 4)):
        assert np.allclose(matrix_of_xyzw(q), Rotation.from_quat(q).as_matrix(), atol=1e-15)
    unit = Rotation.random(10, random_state=2).as_quat()
    for q in unit:
        assert np.allclose(matrix_of_xyzw(q, normalise=False), matrix_of_xyzw(q), atol=1e-15)


def test_the_matrix_of_a_rotation_vector_is_scipys_down_to_tiny_angles():
    rng = np.random.default_rng(4)
    for scale in (1e-7, 1e-4, 1e-2, 1.0, 3.0):
        for v in rng.normal(size=(300, 3)) * scale:
            assert np.allclose(matrix_of_rotvec(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-15)
    assert np.array_equal(matrix_of_rotvec(np.zeros(3)), np.eye(3))
