"""The braking map (paper Remark 1): braking properties and modal limits sampled over the workspace.

Offline, configurations q of the moving joints are sampled (Halton, grid or uniform
random) and, per configuration, stored in a Parquet file:

- the modal limits of the symmetric methods (``conservative``, ``optimized``): the
  half-widths of the modal velocity, acceleration and jerk boxes in the modal basis of
  M(q) (coordinate i of ascending eigenvalue m_i), chosen so that they hold at every
  *design state* of the map: rest (dq = 0) and the 2^n velocity vertices below;
- per planner method (``mb.METHODS``: ``conservative``, ``optimized``, ``orthant`` and any
  later planner mode), the worst-case stopping time, end-effector path length and
  displacement (``robot.predict``) and the largest stopping angle per joint.

**Worst case** means the maximum, each quantity on its own, over the 2^n velocity-sign
vertices ``dq = s * speed * dq_max``, ``s`` in {-1, +1}^n, with ``ddq = 0`` at the
trigger. It is not a bound over interior velocities or a non-zero ddq at the trigger.
The orthant box depends on the braking direction ``sign(Q^T dq)``, not on the
configuration alone, so the map stores its braking properties but no orthant limits.

At run time :meth:`BrakingMap.query` returns the stored values of the nearest sample,
interpolated ones, or the cautious maximum over the nearest samples, and the stored modal
limits checked at the actual configuration: against the actual M(q) and its modal basis
(:func:`~modalbrake.map.boxes.feasible_modal_box`), scaled down where a joint limit would be exceeded, so the
returned limits always hold at the queried configuration.

Every batch runs through :func:`modalbrake.sweep.map_jobs` (local processes by default,
a Dask cluster with ``scheduler=``), in chunks of configurations; the file content does
not depend on where or in how many chunks it ran.

The file is tamper-evident: it records the SHA-256 of its own bytes and of its content
(columns and metadata), and :meth:`BrakingMap.load` refuses a file whose hashes, schema or
metadata do not check out with :class:`modalbrake.errors.CorruptMapError`. :meth:`BrakingMap.save`
replaces the file atomically (docs/braking_map.md).

The parts: :mod:`.recipe` (the robot as plain values), :mod:`.sampling` (configurations
and design states), :mod:`.boxes` (the modal boxes that hold at a configuration),
:mod:`.columns` (the table's columns), :mod:`.build` (the sweep), :mod:`.file` (the
Parquet format and its hashes), :mod:`.query` (:class:`BrakingMap`) and :mod:`.figures`.
"""

from .boxes import SYMMETRIC_METHODS, feasible_modal_box
from .build import build_map
from .columns import column_names
from .file import FORMAT, FORMAT_VERSION, content_sha256
from .query import QUERY_MODES, BrakingMap, MapQuery
from .recipe import RobotRecipe
from .sampling import SAMPLINGS, design_velocities, halton, sample_configurations, state_dynamics, velocity_vertices

__all__ = ["BrakingMap", "FORMAT", "FORMAT_VERSION", "MapQuery", "QUERY_MODES", "RobotRecipe", "SAMPLINGS",
           "SYMMETRIC_METHODS", "build_map", "column_names", "content_sha256", "design_velocities",
           "feasible_modal_box", "halton", "sample_configurations", "state_dynamics", "velocity_vertices"]
