add_library(agglo_fragments src/fragments.cpp src/fragment_sink.cpp src/fragment_analysis.cpp src/fragment_history.cpp src/size_distribution.cpp)
target_include_directories(agglo_fragments PUBLIC include)
target_link_libraries(agglo_fragments PUBLIC agglo_io PRIVATE CGAL::CGAL)
