"""Escape videos: which brain and episodes to show (:mod:`~scenarios.video.config`), the
episodes played and chosen (:mod:`~scenarios.video.episodes`), and their recording into
MP4/GIF or the live viewer (:mod:`~scenarios.video.record`).
"""
