"""A question's pictures, shared by the tablet, the monitor and the export (below all three).

:mod:`.marks` draws a drawing answer's points and angle on the picture, :mod:`.aids` the
candidate spots and named directions that let a person answer a drawing without pointing
precisely. Image pixels everywhere: ``(0, 0)`` the top-left corner, ``x`` right, ``y`` down [px].
"""

__all__: list[str] = []
