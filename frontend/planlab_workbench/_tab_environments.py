"""The *Environments* tab: the open environment (rename, duplicate, download, delete, save), new ones, the gallery."""

from __future__ import annotations

import copy
import json
import pathlib
import tempfile

from . import _geometry as geo
from ._draft import new_environment
from ._tab import Tab, guarded

GALLERY_SIZE = 24


class EnvironmentsTab(Tab):
    def __init__(self, session):
        super().__init__(session)
        gui, ops = self.gui, session.ops
        self._gallery_handles: list = []
        self.gui_share = gui.add_markdown("")
        with gui.add_folder("Current"):
            self.gui_name = gui.add_text("Name", "")
            rename = gui.add_button("Rename")
            rename.on_click(lambda _: ops.submit(self.rename))
            duplicate = gui.add_button("Duplicate")
            duplicate.on_click(lambda _: ops.submit(self.duplicate))
            download = gui.add_button("Download")
            download.on_click(lambda _: self.download())
            delete = gui.add_button("Delete environment", color="red")
            delete.on_click(lambda _: ops.submit(self.delete))
        with gui.add_folder("New", expand_by_default=False):
            self.gui_new_name = gui.add_text("New name", "my-map")
            self.gui_new_origin = gui.add_vector2("Origin (x, y)", (0.0, 0.0), step=1.0, hint="Lower-left corner of the bounds")
            self.gui_new_size = gui.add_vector2("Size (w, h)", (100.0, 60.0), min=(1.0, 1.0), step=1.0)
            create = gui.add_button("Create")
            create.on_click(lambda _: ops.submit(self.create))
        upload = gui.add_upload_button("Upload .json / .geojson", mime_type=".json,.geojson,application/json")
        upload.on_upload(lambda event: ops.submit(self.upload, event.target.value))
        refresh = gui.add_button("Refresh gallery")
        refresh.on_click(lambda _: ops.submit(self.refresh_gallery_guarded))
        self.gui_gallery = gui.add_folder("Gallery")

    def adopt(self, environment: dict) -> None:
        self.gui_name.value = environment.get("name", "")

    def show_share(self, env_id: str | None) -> None:
        self.gui_share.content = f"Share: `?env={env_id}`" if env_id else ""

    # -- gallery ---------------------------------------------------------------------

    def refresh_gallery(self) -> list[dict]:
        session = self.session
        page = session.api.list_environments(offset=0, limit=GALLERY_SIZE)
        items = page["items"]
        thumbnails = []
        for item in items:
            environment = item.get("environment") or session.api.get_environment(item["id"])["environment"]
            thumbnails.append(geo.thumbnail(environment))
        with session.lock:
            for handle in self._gallery_handles:
                handle.remove()
            self._gallery_handles.clear()
            gui = self.gui
            with self.gui_gallery:
                if page.get("total", len(items)) > len(items):
                    self._gallery_handles.append(gui.add_markdown(f"{len(items)} of {page['total']} shown"))
                for item, image in zip(items, thumbnails):
                    name = item.get("name") or item["id"]
                    self._gallery_handles.append(gui.add_image(image, label=f"{name} · rev {item.get('revision', '?')}",
                                                               format="png"))
                    button = gui.add_button(f"Open {name}")
                    button.on_click(lambda _, env_id=item["id"]: session.ops.submit(self.open_guarded, env_id))
                    self._gallery_handles.append(button)
        return items

    @guarded
    def refresh_gallery_guarded(self) -> None:
        self.refresh_gallery()

    def _refresh_later(self) -> None:
        self.session.ops.submit(self.refresh_gallery_guarded)

    @guarded
    def open_guarded(self, env_id: str) -> None:
        self.session.open_environment(env_id)

    # -- the open environment ------------------------------------------------------------

    @guarded
    def create(self) -> None:
        (x0, y0), (width, height) = self.gui_new_origin.value, self.gui_new_size.value
        bounds = [float(x0), float(y0), float(x0) + float(width), float(y0) + float(height)]
        environment = new_environment(self.gui_new_name.value.strip() or "unnamed", bounds)
        stored = self.session.api.upload_environment(environment)
        self.session.adopt(stored)
        self._refresh_later()

    @guarded
    def duplicate(self) -> None:
        session = self.session
        if session.draft is None:
            return
        environment = copy.deepcopy(session.draft.environment)
        environment["name"] = f"{environment.get('name', 'unnamed')}-copy"
        stored = session.api.upload_environment(environment)
        session.adopt(stored)
        self._refresh_later()
        self.notify("Duplicated", f"Now editing {environment['name']}.", seconds=4.0)

    @guarded
    def rename(self) -> None:
        session = self.session
        if session.draft is None:
            return
        with session.lock:
            session.draft.set_name(self.gui_name.value.strip() or "unnamed")
        self.save()

    @guarded
    def delete(self) -> None:
        session = self.session
        if session.draft is None or session.draft.env_id is None:
            return
        name = session.draft.environment.get("name")
        session.api.delete_environment(session.draft.env_id)
        with session.lock:
            session.draft = None
            session.show_url(None)
        items = self.refresh_gallery()
        if items:
            session.open_environment(items[0]["id"])
        session.set_status()
        self.notify("Deleted", f"Environment {name} was deleted.", seconds=4.0)

    @guarded
    def upload(self, uploaded) -> None:
        suffix = ".geojson" if uploaded.name.lower().endswith(".geojson") else ".json"
        with tempfile.TemporaryDirectory() as folder:
            # The browser's file name is never used as a path: only its suffix picks the format.
            path = pathlib.Path(folder) / f"upload{suffix}"
            path.write_bytes(uploaded.content)
            stored = self.session.api.upload_environment(path)
        self.session.adopt(stored)
        self._refresh_later()
        self.notify("Uploaded", f"{stored.get('name')} is stored as revision {stored.get('revision')}.", seconds=4.0)

    def download(self) -> None:
        draft = self.session.draft
        if draft is None:
            return
        name = draft.environment.get("name") or "environment"
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name)
        self.session.client.send_file_download(f"{safe}.json", json.dumps(draft.environment, indent=2).encode())

    @guarded
    def save(self) -> None:
        """Write the draft as a new revision; a refusal keeps the drawing and shows the API's reason."""
        session = self.session
        with session.lock:
            if session.draft is None:
                return
            environment = copy.deepcopy(session.draft.environment)
            env_id, revision = session.draft.env_id, session.draft.revision
        if env_id is None:
            stored = session.api.upload_environment(environment)
        else:
            stored = session.api.update_environment(env_id, environment, if_match=revision)
        with session.lock:
            session.draft.mark_saved(stored["id"], stored["revision"])
            session.cspace.forget()
            session.set_status()
        session.show_url(stored["id"])
        self.notify("Saved", f"{stored.get('name')}: revision {stored['revision']}.", color="green", seconds=4.0)
        self._refresh_later()
        session.cspace.request_layer()
