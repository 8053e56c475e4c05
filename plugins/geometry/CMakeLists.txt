# Shared helpers, linked into each geometry plug-in (not part of the kernel).
add_library(csph_geo_common STATIC common/geo.c common/shell.c common/scatter.c)
set_target_properties(csph_geo_common PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
target_link_libraries(csph_geo_common PUBLIC cardiosph::plugin m)
if(TARGET OpenMP::OpenMP_C)
  target_link_libraries(csph_geo_common PRIVATE OpenMP::OpenMP_C)
endif()

foreach(g box land_beam land_ellipsoid biventricle)
  cardiosph_add_plugin(geometry/${g} SOURCES ${g}/${g}.c)
  target_link_libraries(${CARDIOSPH_LAST_PLUGIN_TARGET} PRIVATE csph_geo_common)
endforeach()
# Labelled images through Debian's libnifti2-dev (NIfTI-1 and NIfTI-2). Its packaged CMake
# config names files outside the multiarch folder, so the library is found directly.
find_path(NIFTI2_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
find_library(NIFTI2_LIBRARY nifti2 REQUIRED)
find_package(ZLIB REQUIRED) # the image header is checked before libnifti reads it
cardiosph_add_plugin(geometry/point_cloud SOURCES point_cloud/point_cloud.c point_cloud/cloud_file.c point_cloud/ply.c point_cloud/mesh.c
  point_cloud/fill.c point_cloud/image.c)
target_link_libraries(${CARDIOSPH_LAST_PLUGIN_TARGET} PRIVATE csph_geo_common ${NIFTI2_LIBRARY}
  ZLIB::ZLIB)
target_include_directories(${CARDIOSPH_LAST_PLUGIN_TARGET} PRIVATE ${NIFTI2_INCLUDE_DIR})
target_compile_definitions(${CARDIOSPH_LAST_PLUGIN_TARGET} PRIVATE CSPH_NIFTI=1)

cardiosph_add_plugin(geometry/fibres_constant SOURCES fibres_constant/fibres_constant.c)
cardiosph_add_plugin(geometry/fibres_helix SOURCES fibres_helix/fibres_helix.c)
cardiosph_add_plugin(geometry/fibres_land_p3 SOURCES fibres_helix/fibres_helix.c)
target_compile_definitions(${CARDIOSPH_LAST_PLUGIN_TARGET} PRIVATE LAND_P3)
cardiosph_add_plugin(geometry/laplace_frame SOURCES laplace_frame/laplace_frame.c
  ../common/diffusion.c)
