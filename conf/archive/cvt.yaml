# A centroidal Voronoi tessellation of a task's BC space (pyribs' CVTArchive): `cells` centroids by
# k-means over `samples` uniform points drawn with `seed`, over the grid's ranges (conf/archive/grid.yaml).
_target_: qe.algorithm.archive.cvt
_partial_: true
cells: 1000
ranges: [[-50, 50], [-50, 50]]
qd_score_offset: -50
samples: 100000
seed: 0
