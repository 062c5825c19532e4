# The viewer (ui/, docs/viewer.md): copied into share/kvp/ui of the build tree,
# where kvp-server finds it beside bin/ (Config::ui_dir). three.js comes from
# the npm registry at setup (deploy/setup.sh installs it into build/tools/npm)
# and is copied into share/kvp/ui/vendor; it is looked up when the target
# runs, so a build configured before setup.sh still gets it. Without it the
# page says that the 3D view is not available.
set(ui_out ${PROJECT_BINARY_DIR}/share/kvp/ui)
set(ui_files index.html viewer.js viewer.css)
set(npm ${PROJECT_SOURCE_DIR}/build/tools/npm/node_modules/three)
set(ui_sources)
foreach(f ${ui_files})
  list(APPEND ui_sources ${CMAKE_CURRENT_SOURCE_DIR}/${f})
endforeach()
add_custom_target(kvp_ui ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ui_out}/vendor
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${ui_sources} ${ui_out}
  COMMAND sh -c "for f in build/three.module.js build/three.core.js examples/jsm/controls/OrbitControls.js; do if [ -f \"$1/$f\" ]; then cp -u \"$1/$f\" \"$2/vendor/\"; else echo \"kvp_ui: $1/$f not found: run deploy/setup.sh for the 3D view\"; fi; done" sh ${npm} ${ui_out}
  SOURCES ${ui_sources}
  COMMENT "viewer: ui/ -> share/kvp/ui"
  VERBATIM)
