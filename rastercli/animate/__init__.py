"""Animations: the frames of one scene over time, as PNG files or one video or animated image.

The way a frame goes from plan to disk, one module each:

- plan.py      which frames: frame i of a sequence at `fps` is the scene at t = i / fps,
               i = 0 … total − 1 with total = round(seconds × fps), or a range of those numbers;
- targets.py   where they go: a video file (.mp4 .webm .gif .webp .apng) or a pattern of PNG
               file names;
- resume.py    what is on disk already: temporaries a killed run left, and the frames --resume
               keeps: those that record the making this run would record (rastercli.provenance);
- render.py    rendering on this machine through one Renderer, or
  cluster.py   on a Dask cluster, one Renderer per worker process;
- writers/     the files: frames.py encodes PNG files in a small thread pool while the next frame
               renders, video.py feeds ffmpeg's encoders from a thread (gif.py maps a GIF's
               frames to its palette there), webp.py writes animated WebP itself;
- run.py       the whole run, and joining finished frames into a video (`encode`).

Local and Dask runs encode frames with the same function, output.encode_png_fast, so their files
are byte-identical. Nothing half-written is left under a final name: every frame file is written
under a temporary name and renamed, and a video is assembled under a temporary name and renamed
when complete. A killed process may leave temporaries (output.temporary_file names them); the next
run into the same place removes those of the frames it renders.
"""

from rastercli.animate.plan import FramePlan, plan_frames, video_fps, with_turns
from rastercli.animate.run import AnimationResult, EncodeResult, animate, encode_frames
from rastercli.animate.targets import FrameFiles, VideoFile, check_output, parse_output

__all__ = ["AnimationResult", "EncodeResult", "FrameFiles", "FramePlan", "VideoFile", "animate",
           "check_output", "encode_frames", "parse_output", "plan_frames", "video_fps",
           "with_turns"]
