"""Video of a learned agent driving the physical robot, with its modulation on the HUD."""

from __future__ import annotations

from contextlib import contextmanager

from neuromod.grid import ACTION_NAMES


class AgentVideo:
    """Records the physics run of a transfer: one frame every ``speedup / fps`` simulated seconds."""

    def __init__(self, path, fps: float = 30.0, speedup: float = 8.0, size: int = 640):
        if not (fps > 0 and speedup > 0):
            raise ValueError("fps and speedup must be positive")
        self.path, self.fps, self.speedup, self.size = str(path), float(fps), float(speedup), int(size)
        self.frames = 0

    @contextmanager
    def recording(self, env):
        """Yields (reset options, on_step callback) for ``run_agent``; the MP4 appears only if all went well."""
        from robotsim import RenderConfig, Renderer
        from robotsim.video import VideoWriter

        renderer = Renderer(env.room, RenderConfig(size=self.size))
        frame_dt = self.speedup / self.fps
        state = {"next": 0.0, "hud": {"agent": "SARSA(λ)"}}

        with VideoWriter(self.path, (self.size, self.size), self.fps) as writer:
            def on_tick(sim):
                if sim.time + 1e-9 >= state["next"]:
                    percept = getattr(env, "percept", None)
                    hud = dict(state["hud"])
                    if percept is not None:
                        # Where the robot believes it is against where it is: the failure mode under noise.
                        p = sim.pose()
                        true_cell = env.room.cell_of(p.x, p.y)
                        hud["cell (believed)"] = f"{percept.cell[0]},{percept.cell[1]}"
                        hud["cell (true)"] = f"{true_cell[0]},{true_cell[1]}" + (
                            "" if true_cell == percept.cell else "  LOST")
                    writer.write(renderer.frame(sim, cell_states=None if percept is None else percept.cells, hud=hud))
                    state["next"] += frame_dt

            def on_step(t, reward, action, values):
                state["hud"] = {"step": t + 1, "next": ACTION_NAMES[action], "reward": f"{reward:g}",
                                "alpha": f"{values[0]:.3f}", "gamma": f"{values[1]:.3f}",
                                "lambda": f"{values[2]:.3f}"}

            yield {"on_tick": on_tick}, on_step
            self.frames = writer.frames
