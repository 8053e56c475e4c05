/*
 * A labelled image as a cloud (geometry/point_cloud): a NIfTI-1 or NIfTI-2 file (.nii or
 * .nii.gz, read by Debian's libnifti2). One particle sits at the centre of every voxel whose
 * label is a tissue label, with the voxel's volume; the voxel-to-world map is the sform, else
 * the qform, else the voxel spacings. A tissue voxel beside a voxel whose label names a tag
 * (`label_tags`, e.g. "2 endo": a tissue voxel facing the cavity's label 2 is endocardial) is
 * in that tag's set, with the area of the faces it shares with such voxels and their
 * area-weighted outward normal. Voxels outside the image have label 0. Labels are the raw
 * voxel values (no intensity scaling). The tissue's boundary (every face between a tissue
 * voxel and another) is returned as a triangle mesh, for the cloud's wall distances.
 */
#ifndef CSPH_PC_IMAGE_H
#define CSPH_PC_IMAGE_H

#include <cardiosph/plugin.h>

#include "../common/geo.h"
#include "mesh.h"

typedef struct pc_image_info {
  long long dims[3];
  double voxel_volume; /* m^3 */
  char **names;        /* the tag names, owned here: free with pc_image_free_names */
  int n_names;
} pc_image_info;

/* Reads `path` into c. unit: the length of one coordinate unit when the file's xyz_units
   are unknown. tissue: the tissue labels; label_tags: "VALUE NAME" items. Every label named
   must label a voxel. wall: the boundary faces, indexed for pc_mesh_nearest (not checked as
   a closed manifold: voxels may touch along an edge); the caller frees it. */
int pc_image_read(csph_ctx *ctx, const char *path, double unit, const csph_strings *tissue,
                  const csph_strings *label_tags, geo_cloud *c, pc_image_info *info, pc_mesh *wall);
void pc_image_free_names(pc_image_info *info);

#endif
