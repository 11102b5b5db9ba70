"""Demonstrations: the game file format (`gamefile`), the database of game files by maze and id
(`store`), atomic writes (`atomic`), and the scripted teacher that plays like a person (`teacher`)."""
