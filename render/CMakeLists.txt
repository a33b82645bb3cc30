# Off-screen rendering. Debian's VTK is built for X only; OFFSCREEN.md explains the OSMesa path.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel RenderingCore RenderingOpenGL2 RenderingFreeType RenderingAnnotation
  RenderingContext2D RenderingContextOpenGL2 ChartsCore ViewsContext2D IOImage FiltersSources InteractionStyle)
find_library(OSMESA_LIBRARY OSMesa REQUIRED)
find_package(Threads REQUIRED)

add_library(agglo_render src/osmesa_context.cpp src/frame_renderer.cpp src/images.cpp src/charts.cpp src/chart_svg.cpp
  src/case_images.cpp)
target_include_directories(agglo_render PUBLIC include)
# OSMesa ahead of libGL/libOpenGL, kept even though nothing names it directly at link time, so
# the core GL entry points resolve to OSMesa.
target_link_libraries(agglo_render
  PUBLIC agglo_io "-Wl,--no-as-needed" ${OSMESA_LIBRARY} "-Wl,--as-needed"
  PRIVATE ${VTK_LIBRARIES} PkgConfig::TOMLPP Threads::Threads)
# VTK's rendering back ends register through object factories
vtk_module_autoinit(TARGETS agglo_render MODULES ${VTK_LIBRARIES})
# VTK headers are not ours: keep our warnings for our code
target_compile_options(agglo_render PRIVATE -Wno-conversion -Wno-shadow)
