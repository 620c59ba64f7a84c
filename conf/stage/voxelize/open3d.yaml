_target_: lightsq.stages.voxelize.Voxelize
resolution: 100   # grid cells per axis over [-1, 1]^3; voxel V = 2 / resolution
margin: 2.0       # the mesh's longest half-extent is 1 - margin * V
sign: auto        # inside/outside: winding (generalized winding number, survives holes),
                  # rays (ray-parity vote), auto (winding unless ambiguous, e.g. a soup)
band: 2           # exact distances within this many voxels of the surface (beyond: propagated)
sign_rays: 3      # rays per voxel for the ray vote
seed: ${seed}
