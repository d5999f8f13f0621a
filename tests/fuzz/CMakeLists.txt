# libFuzzer targets (TWINGUARD_FUZZ=ON, Clang): one per reader or algorithm, each with a seed
# corpus in corpus/<name>. scripts/fuzz.sh builds and runs them (docs/reliability.md).
function(twinguard_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN} twinguard_warnings twinguard_sanitize)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

twinguard_fuzzer(urdf tg_model)
twinguard_fuzzer(bvh tg_model)
twinguard_fuzzer(json tg_core)
twinguard_fuzzer(csv tg_report)
twinguard_fuzzer(geometry tg_geometry)
twinguard_fuzzer(pcd tg_recorded)
twinguard_fuzzer(png tg_recorded)
twinguard_fuzzer(lua tg_script)
target_compile_definitions(fuzz_lua PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}")
