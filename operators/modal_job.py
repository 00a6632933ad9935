"""The modal loop of Firmament's long jobs (probe bakes, node-texture bakes): one job step per timer
event, a progress bar and a status line, Esc cancels between steps. An operator mixes it in and
gives `_prepare(context)` (the job, or None after reporting why not) and `_done(job)` (its
report and return set); the job has step() -> fraction done, done, status(), finished, total and
optionally cancel(). Background Blender runs `execute` instead (no event loop)."""
import bpy


class ModalJob:
    _timer = None
    _job = None
    job_label = "Job"             # "Probe bake", "Node texture bake": the reports' first words
    unit = "steps"

    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        job = self._prepare(context)
        if job is None:
            return {'CANCELLED'}
        self._job = job
        wm = context.window_manager
        wm.progress_begin(0, 1000)
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.modal_handler_add(self)
        context.workspace.status_text_set(job.status() + "  (Esc to cancel)")
        return {'RUNNING_MODAL'}

    def _finish(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)

    def _failed(self, job, exc):
        self.report({'ERROR'}, f"{self.job_label} failed after {job.finished} of {job.total} {self.unit}: {exc}")
        return {'CANCELLED'}

    def _cancelled(self, job):
        if hasattr(job, "cancel"):
            job.cancel()
        self.report({'WARNING'}, f"{self.job_label} cancelled: {job.finished} of {job.total} {self.unit} kept; "
                                 "bake again to resume")
        return {'CANCELLED'}

    def modal(self, context, event):
        job = self._job
        if event.type == 'ESC':
            self._finish(context)
            return self._cancelled(job)
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            fraction = job.step()
        except Exception as exc:  # a failed Cycles bake: what is finished stays, the job reports it
            self._finish(context)
            return self._failed(job, exc)
        context.window_manager.progress_update(int(fraction * 1000))
        context.workspace.status_text_set(job.status() + "  (Esc to cancel)")
        if job.done:
            self._finish(context)
            return self._done(job)
        return {'RUNNING_MODAL'}
