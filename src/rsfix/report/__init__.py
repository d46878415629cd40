"""Self-contained HTML reports of what a correction did (``--report FILE.html``): :mod:`.page` builds the
page (images as data URIs, no network), :mod:`.charts` draws its charts (matplotlib, the optional
extra ``rsfix[report]``), :mod:`.build` fills it for a video, a still and an evaluation."""
