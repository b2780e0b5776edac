"""Fan triangulation of polygon meshes, as core/src/geometry/triangles.h has it (the divergence and the UV
raster both triangulate this way)."""

import numpy


def fan_triangles(face_sizes, face_vertices):
    """(#T, 3) vertex indices of every polygon's fan (corner 0, k, k + 1), in face order."""
    offsets = numpy.concatenate([[0], numpy.cumsum(face_sizes)])
    fan = face_sizes - 2
    face_of_triangle = numpy.repeat(numpy.arange(face_sizes.size), fan)
    first_triangle = numpy.concatenate([[0], numpy.cumsum(fan)])[:-1]
    k = numpy.arange(face_of_triangle.size) - first_triangle[face_of_triangle] + 1  # 1 .. size - 2
    first = offsets[face_of_triangle]
    corners = numpy.stack([first, first + k, first + k + 1], axis=1)
    return face_vertices[corners]
