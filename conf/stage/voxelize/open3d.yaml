_target_: lightsq.stages.voxelize.Voxelize
resolution: 100   # grid cells per axis over [-1, 1]^3; voxel V = 2 / resolution
margin: 2.0       # the mesh's longest half-extent is 1 - margin * V
sign_rays: 3      # rays voting for inside/outside (robust on meshes with small holes)
seed: ${seed}
