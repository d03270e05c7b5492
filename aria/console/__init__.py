"""The operator console and the Expression Creation module, in Dear ImGui on the stage.

- :mod:`.imgui_renderer` draws ImGui's draw data with moderngl (1.92 texture API);
- :mod:`.glfw_input` maps glfw callbacks to ImGui's io;
- :mod:`.overlay` is an ImGui layer drawn over the stage (window or offscreen);
- :mod:`.logic` is what every console control does (queued compositor commands);
- :mod:`.panels` draws the console; :mod:`.editor` is ``aria edit``;
- :mod:`.attach` puts a layer on a :class:`aria.stage.window.StageWindow`."""
