"""The stage (SPEC §4): glTF actors drawn with moderngl, in a window or offscreen.

Import the submodules you need: :mod:`aria.stage.clips` (body animations,
numpy only), :mod:`aria.stage.offscreen` (EGL images, PNG), :mod:`aria.stage.window`
(glfw), :mod:`aria.stage.gltf` (files); MP4 with sound is
:mod:`aria.performing.encode`. This
package file imports nothing, so the show can use clips without OpenGL."""
