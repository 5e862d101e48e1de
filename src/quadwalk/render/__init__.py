"""Render stage: pictures of what the other stages produce.

It owns everything a person looks at: plots of the path graph drawn like the
paper's Fig. 3 (numbered circles, faint candidate tangents, the thick path with
labelled arcs and lines) and of an animation (:mod:`quadwalk.render.plots`),
headless OpenGL frames of the shaded dog (:mod:`quadwalk.render.gl`) and
MP4/GIF/PNG files of them (:mod:`quadwalk.render.video`). It reads path
graphs, paths and Animations and never changes them.
"""

from quadwalk.render.plots import plot_path_graph, save_figure

__all__ = ["plot_path_graph", "save_figure"]
