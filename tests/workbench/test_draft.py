"""The drawing model: every edit is one undoable step; saving marks the draft clean."""

from planlab_workbench._draft import Draft, footprint_size, new_environment


def make() -> Draft:
    return Draft(new_environment("t", [0, 0, 100, 60]), env_id="e1", revision=1)


def test_edits_undo_and_redo_in_order():
    draft = make()
    assert not draft.dirty and not draft.can_undo
    index = draft.add_obstacle([[10, 10], [20, 10], [20, 20]])
    draft.move_obstacle(index, 1, 2)
    draft.move_vertex(index, 0, 0, 0)
    assert draft.obstacles[0]["polygon"] == [[0.0, 0.0], [21, 12], [21, 22]]
    assert draft.dirty
    assert draft.undo() and draft.obstacles[0]["polygon"][0] == [11, 12]
    assert draft.undo() and draft.obstacles[0]["polygon"][0] == [10, 10]
    assert draft.undo() and draft.obstacles == []
    assert not draft.undo()
    assert draft.redo() and len(draft.obstacles) == 1
    draft.delete_obstacle(0)
    assert not draft.can_redo  # a new edit drops the redo branch


def test_obstacle_ids_stay_unique():
    draft = make()
    draft.add_obstacle([[1, 1], [2, 1], [2, 2]])
    draft.add_obstacle([[3, 1], [4, 1], [4, 2]])
    draft.delete_obstacle(0)
    draft.add_obstacle([[5, 1], [6, 1], [6, 2]])
    ids = [o["id"] for o in draft.obstacles]
    assert len(set(ids)) == len(ids)


def test_pose_robot_and_name_edits_and_save_state():
    draft = make()
    draft.set_pose("start", 5, 6, 90)
    draft.set_robot_box(8, 4, 0.5)
    draft.set_name("renamed")
    assert draft.environment["start"] == [5.0, 6.0, 90.0]
    assert footprint_size(draft.environment["robot"]) == (8, 4)
    assert draft.environment["name"] == "renamed"
    draft.mark_saved("e1", 2)
    assert not draft.dirty and draft.revision == 2
    draft.undo()
    assert draft.dirty and draft.environment["name"] == "t"


def test_a_no_op_edit_is_not_an_undo_step():
    draft = make()
    draft.set_name("t")
    assert not draft.can_undo
