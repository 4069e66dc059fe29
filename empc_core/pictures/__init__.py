"""A question's pictures, shared by the tablet, the monitor and the export (below all three).

:mod:`.marks` draws a drawing answer's points and angle on the picture, :mod:`.aids` the
candidate spots and named directions that let a person answer a drawing without pointing
precisely, :mod:`.images` the picture as RGB array and PNG bytes and an answer in
a few words. Image pixels everywhere: ``(0, 0)`` the top-left corner, ``x`` right, ``y`` down [px].
"""

__all__: list[str] = []
