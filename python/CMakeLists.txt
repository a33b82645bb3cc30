# agglo._core, the compiled part of the Python package: built into python/agglo/ itself, so that
# `PYTHONPATH=python python3 -c "import agglo"` finds it in the checkout (no pip, no venv).
# NO_EXTRAS: no link-time optimisation over the static libraries (their code is optimised already)
pybind11_add_module(agglo_python_core MODULE NO_EXTRAS src/core.cpp)
set_target_properties(agglo_python_core PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY
                                                   ${CMAKE_CURRENT_SOURCE_DIR}/agglo)
target_link_libraries(agglo_python_core PRIVATE agglo_commands)
